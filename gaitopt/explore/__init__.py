"""The interactive gait explorer (``gaitopt explore``): a local web page served by Bokeh.

The layer above the views and below the command line. Its modules, in the order the page
uses them:

* :mod:`~gaitopt.explore.fields`: the inputs (Am, Om, phim, tp, F, C, theta_b(0), steps), their
  units, ranges and the parsing of a typed value;
* :mod:`~gaitopt.explore.gait_view`: what the page shows of one gait (the climb, velocity,
  Floquet multipliers, hardware check, motor profiles), as plain numbers;
* :mod:`~gaitopt.explore.cloud`: the reachable velocities from the sweep core, cached per robot;
* :mod:`~gaitopt.explore.tasks`: the long work (optimiser, cloud, export) in a worker process;
* :mod:`~gaitopt.explore.drawing`: what a redraw sends (plot data, ranges, readout HTML);
* :mod:`~gaitopt.explore.page`: the Bokeh document (widgets, plots, callbacks);
* :mod:`~gaitopt.explore.server`: the Bokeh server on a local port.

Bokeh is an optional dependency (``pip install "gaitopt[explore]"``); only
:mod:`~gaitopt.explore.page` and :func:`~gaitopt.explore.server.start` import it, so this
package and the command line load without it.
"""
