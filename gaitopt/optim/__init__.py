"""Gait optimisation: multiple shooting over one periodic stride, solved with IPOPT.

:mod:`~gaitopt.optim.shooting` transcribes the stride (shooting nodes, continuity, reset map,
periodicity) and its Poincare map; :mod:`~gaitopt.optim.optimizer` builds the NLP once per
robot and solves :class:`~gaitopt.core.problem.Problem` instances
(:class:`~gaitopt.optim.optimizer.GaitOptimizer`, :class:`~gaitopt.optim.optimizer.GaitSolution`).
"""
