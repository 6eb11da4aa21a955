"""Per-glider formation controllers: the enhanced DMPC of Lu et al. (2026), conventional MPC and ADRC, with the node that runs one of them for one glider.

Skeleton: this package is laid out and builds, but holds no working code yet; see the project's issues for what fills it.
"""
