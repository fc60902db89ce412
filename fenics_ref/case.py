"""Reading and checking the case JSON (docs/case-json.md), no FEniCSx needed.

Every physical parameter must be present; only the ``mesh`` block is optional
(the reference picks defaults).  Unknown keys, wrong types and out-of-range
values raise :class:`CaseError` with the dotted key path in the message.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

SCHEMA = "iksph-case/1"
CASES = ("kirsch", "lined-circular", "crack-block", "lined-tunnel")

BOUNDARY = {
    "kirsch": "exact-traction",
    "lined-circular": "exact-traction",
    "crack-block": "confining",
    "lined-tunnel": "rollers-traction",
}
MATERIALS = {
    "kirsch": ("rock",),
    "lined-circular": ("rock", "lining"),
    "crack-block": ("block",),
    "lined-tunnel": ("rock", "lining"),
}
GEOMETRY = {
    "kirsch": ("radius",),
    "lined-circular": ("excavation_radius", "lining_thickness"),
    "crack-block": ("crack_half_length",),
    "lined-tunnel": ("span", "height", "lining_thickness"),
}
LOADS = {
    "kirsch": ("far_field", "internal_pressure"),
    "lined-circular": ("internal_pressure",),
    "crack-block": ("crack_pressure", "confining_pressure"),
    "lined-tunnel": ("depth", "gravity", "lateral_ratio", "stress_release_ratio",
                     "internal_pressure"),
}
MATERIAL_REQUIRED = ("E", "nu")
MATERIAL_OPTIONAL = ("rho", "cohesion", "friction_angle_deg", "tensile_strength")
STRENGTH_KEYS = ("cohesion", "friction_angle_deg", "tensile_strength")
# mesh controls: size_far, size_near as in docs/case-json.md; geometry_order is
# an optional addition of the reference (1 = straight-sided, 2 = curved cells).
MESH_KEYS = ("size_far", "size_near", "geometry_order")
TOP_REQUIRED = ("schema", "case", "domain", "materials", "geometry", "loads", "boundary")
TOP_OPTIONAL = ("mesh",)


class CaseError(ValueError):
    """A malformed case file: the message names the key and the value."""


@dataclass
class Material:
    E: float
    nu: float
    rho: float | None = None
    cohesion: float | None = None
    friction_angle_deg: float | None = None
    tensile_strength: float | None = None

    @property
    def lam(self) -> float:
        return self.E * self.nu / ((1 + self.nu) * (1 - 2 * self.nu))

    @property
    def mu(self) -> float:
        return self.E / (2 * (1 + self.nu))


@dataclass
class Case:
    case: str
    width: float
    height: float
    materials: dict[str, Material]
    geometry: dict[str, float]
    loads: dict[str, Any]
    boundary: str
    mesh: dict[str, float] = field(default_factory=dict)
    raw: dict = field(default_factory=dict)
    source: str = "<dict>"


def _num(value, path, *, positive=False, nonneg=False, lo=None, hi=None):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(f"{path}: expected a number, got {json.dumps(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise CaseError(f"{path}: expected a finite number, got {value!r}")
    if positive and not v > 0:
        raise CaseError(f"{path}: must be > 0, got {value!r}")
    if nonneg and not v >= 0:
        raise CaseError(f"{path}: must be >= 0, got {value!r}")
    if lo is not None and not v > lo:
        raise CaseError(f"{path}: must be > {lo}, got {value!r}")
    if hi is not None and not v < hi:
        raise CaseError(f"{path}: must be < {hi}, got {value!r}")
    return v


def _obj(value, path):
    if not isinstance(value, dict):
        raise CaseError(f"{path}: expected an object, got {json.dumps(value)[:60]}")
    return value


def _keys(d, path, required, optional=()):
    for k in d:
        if k not in required and k not in optional:
            allowed = ", ".join(list(required) + list(optional))
            raise CaseError(f"unknown key '{path}{k}' (allowed here: {allowed})")
    for k in required:
        if k not in d:
            raise CaseError(f"missing key '{path}{k}'")


def _material(d, path) -> Material:
    d = _obj(d, path)
    _keys(d, path + ".", MATERIAL_REQUIRED, MATERIAL_OPTIONAL)
    m = Material(E=_num(d["E"], path + ".E", positive=True),
                 nu=_num(d["nu"], path + ".nu", lo=-1.0, hi=0.5))
    if "rho" in d:
        m.rho = _num(d["rho"], path + ".rho", positive=True)
    if "cohesion" in d:
        m.cohesion = _num(d["cohesion"], path + ".cohesion", positive=True)
    if "friction_angle_deg" in d:
        m.friction_angle_deg = _num(d["friction_angle_deg"], path + ".friction_angle_deg",
                                    nonneg=True, hi=90.0)
    if "tensile_strength" in d:
        m.tensile_strength = _num(d["tensile_strength"], path + ".tensile_strength",
                                  positive=True)
    return m


def parse_case(raw: Any, source: str = "<dict>") -> Case:
    """Check a decoded case JSON object and return a :class:`Case`."""
    raw = _obj(raw, "case file")
    _keys(raw, "", TOP_REQUIRED, TOP_OPTIONAL)
    if raw["schema"] != SCHEMA:
        raise CaseError(f"schema: expected \"{SCHEMA}\", got {json.dumps(raw['schema'])}")
    name = raw["case"]
    if name not in CASES:
        raise CaseError(f"case: unknown case {json.dumps(name)} (one of {', '.join(CASES)})")

    dom = _obj(raw["domain"], "domain")
    _keys(dom, "domain.", ("width", "height"))
    width = _num(dom["width"], "domain.width", positive=True)
    height = _num(dom["height"], "domain.height", positive=True)

    mats_raw = _obj(raw["materials"], "materials")
    _keys(mats_raw, "materials.", MATERIALS[name])
    mats = {k: _material(mats_raw[k], f"materials.{k}") for k in MATERIALS[name]}

    geo_raw = _obj(raw["geometry"], "geometry")
    _keys(geo_raw, "geometry.", GEOMETRY[name])
    geo = {k: _num(geo_raw[k], f"geometry.{k}", positive=True) for k in GEOMETRY[name]}

    loads_raw = _obj(raw["loads"], "loads")
    _keys(loads_raw, "loads.", LOADS[name])
    loads: dict[str, Any] = {}
    for k in LOADS[name]:
        if k == "far_field":
            ff = _obj(loads_raw[k], "loads.far_field")
            _keys(ff, "loads.far_field.", ("sxx", "syy", "sxy"))
            loads[k] = {c: _num(ff[c], f"loads.far_field.{c}") for c in ("sxx", "syy", "sxy")}
        elif k in ("depth", "gravity"):
            loads[k] = _num(loads_raw[k], f"loads.{k}", nonneg=True)
        elif k == "lateral_ratio":
            loads[k] = _num(loads_raw[k], f"loads.{k}", nonneg=True)
        elif k == "stress_release_ratio":
            loads[k] = _num(loads_raw[k], f"loads.{k}", nonneg=True)
            if loads[k] > 1.0:
                raise CaseError(f"loads.{k}: must lie in [0, 1], got {loads_raw[k]!r}")
        else:  # pressures: any sign is mechanically meaningful
            loads[k] = _num(loads_raw[k], f"loads.{k}")

    boundary = raw["boundary"]
    if boundary != BOUNDARY[name]:
        raise CaseError(f"boundary: case {name} needs \"{BOUNDARY[name]}\", got {json.dumps(boundary)}")

    mesh: dict[str, float] = {}
    if "mesh" in raw:
        m = _obj(raw["mesh"], "mesh")
        _keys(m, "mesh.", (), MESH_KEYS)
        for k in ("size_far", "size_near"):
            if k in m:
                mesh[k] = _num(m[k], f"mesh.{k}", positive=True)
        if "geometry_order" in m:
            if m["geometry_order"] not in (1, 2) or isinstance(m["geometry_order"], bool):
                raise CaseError(f"mesh.geometry_order: must be 1 or 2, got {json.dumps(m['geometry_order'])}")
            mesh["geometry_order"] = int(m["geometry_order"])

    case = Case(name, width, height, mats, geo, loads, boundary, mesh, raw, source)
    _check_fit(case)
    return case


def _check_fit(c: Case) -> None:
    """The opening / crack must fit in the domain."""
    half = 0.5 * min(c.width, c.height)
    g = c.geometry
    if c.case == "kirsch" and not g["radius"] < half:
        raise CaseError(f"geometry.radius: {g['radius']} does not fit in the domain")
    if c.case == "lined-circular":
        if not g["lining_thickness"] < g["excavation_radius"]:
            raise CaseError(f"geometry.lining_thickness: {g['lining_thickness']} must be below "
                            f"excavation_radius {g['excavation_radius']}")
        if not g["excavation_radius"] < half:
            raise CaseError(f"geometry.excavation_radius: {g['excavation_radius']} does not fit in the domain")
    if c.case == "crack-block" and not g["crack_half_length"] < 0.5 * c.width:
        raise CaseError(f"geometry.crack_half_length: {g['crack_half_length']} does not fit in the block")
    if c.case == "lined-tunnel":
        from .geometry import Horseshoe
        try:
            Horseshoe(g["span"], g["height"]).offset(g["lining_thickness"])
        except ValueError as e:
            raise CaseError(f"geometry: {e}") from None
        if not (0.5 * g["height"] < 0.5 * c.height and 0.5 * g["span"] < 0.5 * c.width):
            raise CaseError("geometry: the tunnel section does not fit in the domain")
        if c.materials["rock"].rho is None:
            raise CaseError("missing key 'materials.rock.rho' (needed for the in-situ stress)")


def load_case(path: str | Path) -> Case:
    """Read and check a case JSON file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise CaseError(f"cannot read case file {path}: {e.strerror}") from None
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as e:
        raise CaseError(f"{path}: malformed JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    return parse_case(raw, str(path))


def strength_of(c: Case, name: str = "lining"):
    """The Mohr-Coulomb / cut-off strength of a material, or CaseError."""
    from .failure import Strength
    m = c.materials[name]
    missing = [k for k in STRENGTH_KEYS if getattr(m, k) is None]
    if missing:
        raise CaseError(f"missing key 'materials.{name}.{missing[0]}' (needed by first-crack)")
    return Strength(m.cohesion, m.friction_angle_deg, m.tensile_strength)


def default_case(name: str) -> dict:
    """The cases.md default of each case, as a case JSON object."""
    rock3 = {"E": 10.0e9, "nu": 0.27, "rho": 2550.0}
    c25 = {"E": 28.0e9, "nu": 0.20, "rho": 2450.0, "cohesion": 4.16e6,
           "friction_angle_deg": 37.0, "tensile_strength": 1.78e6}
    base = {"schema": SCHEMA, "case": name, "domain": {"width": 60.0, "height": 60.0},
            "boundary": BOUNDARY[name]}
    if name == "kirsch":
        base.update(materials={"rock": rock3}, geometry={"radius": 3.05},
                    loads={"far_field": {"sxx": -1.0e6, "syy": -2.0e6, "sxy": 0.0},
                           "internal_pressure": 0.0})
    elif name == "lined-circular":
        base.update(materials={"rock": rock3, "lining": c25},
                    geometry={"excavation_radius": 3.05, "lining_thickness": 0.6},
                    loads={"internal_pressure": 1.0e6})
    elif name == "crack-block":
        base.update(domain={"width": 1.0, "height": 1.0},
                    materials={"block": {"E": 10.0e9, "nu": 0.25, "rho": 2500.0}},
                    geometry={"crack_half_length": 0.1},
                    loads={"crack_pressure": 1.0e6, "confining_pressure": 1.0e6})
    elif name == "lined-tunnel":
        base.update(materials={"rock": rock3, "lining": c25},
                    geometry={"span": 6.1, "height": 7.8, "lining_thickness": 0.6},
                    loads={"depth": 490.0, "gravity": 9.81, "lateral_ratio": 1.0,
                           "stress_release_ratio": 0.9, "internal_pressure": 1.0e6})
    else:
        raise KeyError(name)
    return json.loads(json.dumps(base))
