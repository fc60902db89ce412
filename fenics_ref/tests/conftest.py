"""Shared fixtures: each (case, level) is solved once per session.

Level 0 is the default mesh of the case module; level 1 halves size_near and
size_far (the size field's distances are geometric, so the element size
halves everywhere).  Measured numbers go to ``record`` and are printed in the
pytest summary (and written to $FENICS_REF_REPORT as JSON when set).
"""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from fenics_ref.case import default_case, parse_case

REPORT: dict = {}


def record(key, value):
    REPORT[key] = value


def case_at(name, level=0, **overrides):
    """Case object of the cases.md default, at mesh level, with overrides.

    overrides: dotted keys, e.g. {"geometry.crack_half_length": 0.02}.
    """
    from fenics_ref.cases import module_for
    d = default_case(name)
    for k, v in overrides.items():
        node = d
        *path, last = k.split(".")
        for p in path:
            node = node.setdefault(p, {})
        node[last] = v
    c = parse_case(d)
    mod = module_for(name)
    defaults = mod.default_mesh(c) if hasattr(mod, "default_mesh") else dict(mod.DEFAULT_MESH)
    if level:
        f = 0.5 ** level
        d.setdefault("mesh", {})
        d["mesh"].update(size_near=defaults["size_near"] * f, size_far=defaults["size_far"] * f)
        c = parse_case(d)
    return c


_CACHE: dict = {}


def solved(name, level=0, **overrides):
    key = (name, level, tuple(sorted(overrides.items())))
    if key not in _CACHE:
        from fenics_ref.cases import solve
        c = case_at(name, level, **overrides)
        t0 = time.perf_counter()
        sol = solve(c)
        wall = time.perf_counter() - t0
        _CACHE[key] = (c, sol, wall)
        tag = name + (f"[L{level}]" if level else "") + ("".join(f"[{k}={v}]" for k, v in overrides.items()))
        record(f"{tag} solve wall s", round(wall, 2))
        record(f"{tag} cells/dofs", f"{sol.meta['mesh']['cells']}/{sol.meta['dofs']}")
    return _CACHE[key]


def stress_error(fe: dict, ex, idx=None):
    """Per-point max component error / Frobenius norm of the reference stress.

    ex: (sxx, syy, sxy) arrays.  The norm counts sxy twice (tensor norm).
    """
    sxx, syy, sxy = (np.asarray(e) for e in ex)
    norm = np.sqrt(sxx**2 + syy**2 + 2 * sxy**2)
    d = np.max(np.abs(np.array([fe["sxx"] - sxx, fe["syy"] - syy, fe["sxy"] - sxy])), axis=0)
    return d / norm


def relative_change(a: dict, b: dict):
    """Stress change between two solutions at the same probes (per point, vs b)."""
    return stress_error(a, (b["sxx"], b["syy"], b["sxy"]))


def ring(radii, angles_deg, centre=(0.0, 0.0)):
    r, t = np.meshgrid(np.asarray(radii, float), np.radians(angles_deg), indexing="ij")
    return (centre[0] + (r * np.cos(t)).ravel(), centre[1] + (r * np.sin(t)).ravel())


def pytest_terminal_summary(terminalreporter):
    if not REPORT:
        return
    terminalreporter.section("fenics_ref measured values")
    for k in sorted(REPORT):
        v = REPORT[k]
        terminalreporter.write_line(f"{k}: {v:.3e}" if isinstance(v, float) and abs(v) < 1e-2 and v
                                    else f"{k}: {v}")
    path = os.environ.get("FENICS_REF_REPORT")
    if path:
        with open(path, "w") as f:
            json.dump(REPORT, f, indent=2, sort_keys=True, default=str)


@pytest.fixture
def rec():
    return record
