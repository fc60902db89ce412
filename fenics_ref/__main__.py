"""Command line: ``python -m fenics_ref solve|first-crack ...``.

    python -m fenics_ref solve --case CASE.json --probes PROBES.csv --out OUT.csv
        writes OUT.csv (id,x,y,region,ux,uy,sxx,syy,sxy,szz,s1,s3), the field
        file OUT.vtu (ParaView / meshio) and OUT.json (mesh, dofs, times, case).
    python -m fenics_ref first-crack --case CASE.json [--p-max PA]
        prints the first-crack report as JSON on stdout.

A malformed case or probes file, or an unknown key, prints one message on
stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .case import CaseError, load_case


def _versions():
    out = {}
    try:
        import dolfinx
        import gmsh
        import meshio
        import numpy
        out = {"dolfinx": dolfinx.__version__, "gmsh": gmsh.__version__,
               "meshio": meshio.__version__, "numpy": numpy.__version__}
    except Exception:  # pragma: no cover
        pass
    return out


def cmd_solve(args) -> int:
    from .output import read_probes, write_field, write_json, write_probes
    case = load_case(args.case)
    ids, x, y = read_probes(args.probes)
    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise CaseError(f"--out: expected a .csv path, got '{out}'")
    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    import dolfinx_solver  # noqa: F401  (before dolfinx)
    from .cases import solve
    sol = solve(case)
    t_solve = time.perf_counter() - t0
    t1 = time.perf_counter()
    res = sol.evaluate(x, y)
    t_probe = time.perf_counter() - t1
    write_probes(out, ids, x, y, res)
    field = out.with_suffix(".vtu")
    write_field(field, sol)
    meta = {
        "case": case.case,
        "case_file": str(Path(args.case).resolve()),
        "probes": {"file": str(Path(args.probes).resolve()), "count": len(ids),
                   "outside": int(sum(r == "outside" for r in res["region"]))},
        "outputs": {"probes_csv": out.name, "field_file": field.name,
                    "field_format": "VTU, quadratic triangles (triangle6), one node set per cell"},
        **sol.meta,
        "solve_wall_s": t_solve,
        "probe_eval_s": t_probe,
        "versions": _versions(),
        "case_echo": case.raw,
    }
    write_json(out.with_suffix(".json"), meta)
    print(f"fenics_ref: {case.case}: {meta['mesh']['cells']} cells, {meta['dofs']} dofs, "
          f"solved in {t_solve:.2f} s; wrote {out}, {field.name}, {out.with_suffix('.json').name}",
          file=sys.stderr)
    return 0


def cmd_first_crack(args) -> int:
    from .case import strength_of
    case = load_case(args.case)
    if case.case not in ("lined-tunnel", "lined-circular"):
        raise CaseError(f"case: first-crack needs lined-tunnel or lined-circular, got \"{case.case}\"")
    strength_of(case, "lining")
    if not args.p_max > 0:
        raise CaseError(f"--p-max: must be > 0, got {args.p_max}")
    import dolfinx_solver  # noqa: F401  (before dolfinx)
    from .firstcrack import first_crack
    report = first_crack(case, p_max=args.p_max, n_scan=args.n_scan)
    report["case_echo"] = case.raw
    json.dump(report, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fenics_ref",
                                 description="FEniCSx plane-strain elastic reference of iksph")
    sub = ap.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="solve a case and evaluate probes")
    s.add_argument("--case", required=True, help="case JSON (docs/case-json.md)")
    s.add_argument("--probes", required=True, help="CSV with header id,x,y")
    s.add_argument("--out", required=True, help="output CSV; .vtu and .json are written beside it")
    s.set_defaults(func=cmd_solve)
    f = sub.add_parser("first-crack", help="first-crack internal pressure of the lining")
    f.add_argument("--case", required=True, help="case JSON (lined-tunnel or lined-circular)")
    f.add_argument("--p-max", type=float, default=50e6, help="pressure cap in Pa (default 50e6)")
    f.add_argument("--n-scan", type=int, default=2000, help="scan intervals up to the cap")
    f.set_defaults(func=cmd_first_crack)
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except CaseError as e:
        print(f"fenics_ref: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
