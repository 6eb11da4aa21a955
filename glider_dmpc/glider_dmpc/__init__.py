"""Per-glider formation controllers of Lu et al. (2026): enhanced DMPC, conventional MPC, ADRC.

Work in progress (issue 4). Core building blocks exist and are tested:
``prediction_model`` (the printed Ad, Bd; DARE terminal weight and gain), ``qp``
(condensed QP of Eqs. 25-27 with OSQP and DAQP backends), ``observer`` (Eqs. 29-31),
``tube`` (RPI outer approximation and constraint tightening), ``precompensation``,
``fallback``, ``rui``, ``blending``, ``modes`` (the mode machine), ``adrc``.
Not yet: the controller step functions that compose them (reference from the
leader's prediction, neighbour handling), the conventional-MPC feature switches,
the benchmark, and the node. No controller can be flown yet.
"""
