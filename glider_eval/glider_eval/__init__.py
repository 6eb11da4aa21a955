"""Evaluation over many runs (core: no rclpy; the DDS check runs run_mission.sh as a subprocess).

``sweep`` (runs on Dask, resumable), ``results`` (results.csv and plan.json), ``tuning`` (the
baselines' grids), ``aggregate`` (summaries with confidence intervals), ``compare_cli``
(bringup_scripts/compare.sh), ``figures``, ``report`` and ``report_cli``
(bringup_scripts/report.sh). See docs/evaluation.md and docs/report.md.
"""
