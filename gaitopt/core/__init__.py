"""The bottom layer: inputs and plain data, no model.

The robot file (:mod:`~gaitopt.core.robot`), the gait parameters (:mod:`~gaitopt.core.gait`),
gait design problems (:mod:`~gaitopt.core.problem`), the shared result vocabulary
(:mod:`~gaitopt.core.results`), file input and output (:mod:`~gaitopt.core.fileio`), errors,
the progress bar and the version. Everything else in gaitopt builds on these.
"""
