"""Analytic reference solutions for the verification tests of the SPH engine.

Modules
-------
riemann
    Exact solution of the 1D Riemann problem for an ideal gas (Toro 2009, ch. 4).
sedov
    Sedov-Taylor point-blast similarity solution in planar, cylindrical and spherical
    geometry (Sedov 1959; Landau & Lifshitz, Fluid Mechanics, §106).
"""
from . import riemann, sedov

__all__ = ["riemann", "sedov"]
