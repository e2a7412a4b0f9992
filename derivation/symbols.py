"""Symbols shared by the derivations: normal angles ``a_i`` and torques ``tau_i``."""

import sympy as sp


def angles(names: str) -> list[sp.Symbol]:
    """Real symbols ``a_<name>`` for the inward normal angles of the listed contacts."""
    return [sp.Symbol(f"a_{n}", real=True) for n in names]


def torques(names: str) -> list[sp.Symbol]:
    """Real symbols ``tau_<name>`` for the torques of the listed contacts."""
    return [sp.Symbol(f"tau_{n}", real=True) for n in names]


def wrench(a: sp.Symbol, tau: sp.Symbol) -> sp.Matrix:
    """The wrench ``w_i = (cos a_i, sin a_i, tau_i)`` of a unit frictionless contact force."""
    return sp.Matrix([sp.cos(a), sp.sin(a), tau])
