"""Helpers shared by the case modules."""

from __future__ import annotations

import dolfinx_solver  # noqa: F401  (must be imported before dolfinx)

import numpy as np
import ufl
from petsc4py import PETSc

from dolfinx import fem

from ..meshing import BOTTOM, LEFT, RIGHT, TOP


def mesh_controls(case, defaults: dict) -> dict:
    """Defaults of the case module, overridden by the case JSON ``mesh`` block."""
    out = dict(defaults)
    out.update(case.mesh)
    if out["size_near"] > out["size_far"]:
        out["size_far"] = out["size_near"]
    return out


def constant(msh, value):
    return fem.Constant(msh, PETSc.ScalarType(value))


def in_box(x, y, width, height, tol=1e-9):
    scale = max(width, height)
    return (np.abs(x) <= 0.5 * width + tol * scale) & (np.abs(y) <= 0.5 * height + tol * scale)


def outer_traction_form(sig_exact, v, n, ds):
    """int (sigma_exact . n) . v over the four outer edges."""
    t = ufl.dot(sig_exact, n)
    return ufl.dot(t, v) * ds((LEFT, RIGHT, BOTTOM, TOP))


def rigid_pins(case, exact_u):
    """(point, component, value) removing the rigid motions of a pure traction model.

    Bottom-left corner fixed in x and y, bottom-right corner in y, each to the
    exact displacement there (so the FEM displacement is the exact one's
    gauge); the applied tractions are in equilibrium, so the pins carry no
    load up to quadrature/geometry error (``load_imbalance`` in the metadata).
    """
    W, H = case.width, case.height
    p1, p2 = (-W / 2, -H / 2), (W / 2, -H / 2)
    u1 = exact_u(np.array([p1[0]]), np.array([p1[1]]))
    u2 = exact_u(np.array([p2[0]]), np.array([p2[1]]))
    return [(p1, 0, float(u1[0][0])), (p1, 1, float(u1[1][0])), (p2, 1, float(u2[1][0]))]


def load_imbalance(tractions):
    """Net force of the applied tractions relative to their total magnitude.

    tractions: list of (UFL vector traction, measure) pairs.  The rigid-motion
    pins carry this net force; it is zero in the continuum.
    """
    net = np.zeros(2)
    total = 0.0
    for t, m in tractions:
        net += [fem.assemble_scalar(fem.form(t[i] * m)) for i in range(2)]
        total += fem.assemble_scalar(fem.form(ufl.sqrt(ufl.dot(t, t)) * m))
    return float(np.hypot(*net) / total)
