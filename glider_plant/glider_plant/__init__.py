"""Nonlinear underwater glider plant (depth-dependent buoyancy loss, currents, energy) and the shared simulator node that owns simulated time.

Skeleton: this package is laid out and builds, but holds no working code yet; see the project's issues for what fills it.
"""
