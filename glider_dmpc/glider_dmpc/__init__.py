"""Per-glider formation controllers of Lu et al. (2026): enhanced DMPC, conventional MPC, ADRC.

Work in progress (issue 4). ``controller`` composes one glider's controller
(``make_controller(plan, config)`` with ``enhanced_dmpc_config()``,
``conventional_mpc_config()`` or ``adrc_config()``; one ``step(fix, leader_index,
leader_trajectory)`` per control step) from the building blocks:
``prediction_model`` (the printed Ad, Bd; DARE terminal weight and gain), ``qp``
(condensed QP of Eqs. 25-27, soft output bounds, OSQP and DAQP backends),
``observer`` (Eqs. 29-31), ``tube`` (RPI outer approximation and tightening, not yet
used by the controller), ``precompensation``, ``fallback``, ``rui``, ``blending``,
``modes``, ``adrc``; ``bench_qp`` is the QP benchmark. No ROS node yet.
"""
