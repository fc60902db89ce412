"""fenics_ref: the FEniCSx (DOLFINx 0.11) plane-strain elastic reference of iksph.

Cases of ``shared/spec/cases.md``: ``kirsch``, ``lined-circular``, ``crack-block``
and the staged ``lined-tunnel``, read from the case JSON of
``docs/case-json.md``.  Command line: ``python -m fenics_ref --help``.

The pure-numpy modules (``case``, ``exact``, ``failure``, ``geometry``) import
without DOLFINx; the FEM modules import ``dolfinx_solver`` before ``dolfinx``
as the ``dolfinx-solver-real`` wheel requires.
"""

__version__ = "0.1.0"
