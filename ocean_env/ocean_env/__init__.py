"""Ocean environment of the glider formation simulation: time-varying current field (Lamb-Oseen-type vortices plus a wind-driven current), stratified seawater density (TEOS-10), communication silent zones and scenario files.

Skeleton: this package is laid out and builds, but holds no working code yet; see the project's issues for what fills it.
"""
