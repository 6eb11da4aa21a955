"""Nonlinear underwater glider plant, calibrated to Lu et al. (2026).

Core modules (no ROS): ``parameters`` (GliderParameters.from_paper), ``dynamics``
(GliderPlant: N gliders stepped at once; buoyancy loss with depth; energy),
``kernel`` (the compiled step), ``paper_model`` (the printed Ad, Bd), ``linearize``,
``scenario_plant`` (plant and initial state from an ocean_env scenario),
``plant_check`` and ``bench`` (the calibration report and the benchmark).
The simulator node that owns simulated time comes with a later issue.
See docs/plant.md.
"""
