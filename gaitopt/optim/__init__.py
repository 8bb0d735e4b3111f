"""Gait optimisation: multiple shooting over one periodic stride, solved with IPOPT.

:mod:`~gaitopt.optim.shooting` transcribes the stride (shooting nodes, continuity, reset map,
periodicity) and its Poincare map; :mod:`~gaitopt.optim.limits` intersects a problem's bounds
with the robot's limits; :mod:`~gaitopt.optim.terms` names the NLP's objective terms,
constraint blocks and problem types; :mod:`~gaitopt.optim.seeds` makes the IPOPT starts;
:mod:`~gaitopt.optim.optimizer` builds the NLP once per robot and solves
:class:`~gaitopt.core.problem.Problem` instances
(:class:`~gaitopt.optim.optimizer.GaitOptimizer`, answers in
:class:`~gaitopt.optim.solution.GaitSolution`).
"""
