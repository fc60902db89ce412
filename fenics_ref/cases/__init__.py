"""One module per case: build the gmsh mesh, solve, return a Solution."""

from __future__ import annotations

import importlib

MODULES = {
    "kirsch": "kirsch",
    "lined-circular": "lined_circular",
    "crack-block": "crack_block",
    "lined-tunnel": "lined_tunnel",
}


def module_for(case_name: str):
    return importlib.import_module(f"{__name__}.{MODULES[case_name]}")


def solve(case):
    """Solve a checked :class:`fenics_ref.case.Case`; returns a Solution."""
    return module_for(case.case).solve(case)
