"""Getting somewhere on the wall: the gait library, plans and steering.

A plan is a schedule of gaits (:mod:`gaitopt.core.schedule`), simulated stride by stride
with its transitions by :func:`gaitopt.sim.simulate_schedule`.

* :mod:`~gaitopt.plan.library`: the optimiser's gaits over a grid of headings and speeds,
  cached on disk, with warm re-solves and interpolation for any heading;
* :mod:`~gaitopt.plan.planner`: a schedule through waypoints to a goal (``plan_path``);
* :mod:`~gaitopt.plan.steer`: the stride-level outer loop that estimates the footholds from
  the robot's sensors and re-plans the rest of the climb.
"""
