#!/usr/bin/env bash
# Idempotent setup of the Python environment of the FEniCSx reference.
#
#   scripts/setup-python.sh        creates <repo>/.venv (git-ignored) with
#                                  fenics_ref/requirements.txt; a second call
#                                  is a no-op while the requirements are unchanged
#   IKSPH_PYTHON=/path/python3.12 scripts/setup-python.sh   use that interpreter
#
# Python >= 3.12 is needed (the dolfinx-solver-real wheel).  Search order:
# $IKSPH_PYTHON, python3.12 / python3.13 / python3 on PATH, then the pyenv
# versions ($(pyenv root)/versions/3.1[2-9]*).  Also checks the system
# libraries that libgmsh links (X11/GL) and a C compiler (FFCx compiles the
# forms at run time), installing missing ones with apt-get when run as root.
# The vtk wheel (test reader) needs no system library: its IO modules link only
# libc/libstdc++, and rendering loads GL at run time, so it imports headless.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
REQ="$ROOT/fenics_ref/requirements.txt"
STAMP="$VENV/.iksph-setup-stamp"
SETUP_VERSION=2

log() { echo "setup-python: $*"; }
die() { echo "setup-python: ERROR: $*" >&2; exit 1; }

py_ok() {  # prints the version of a usable Python >= 3.12, fails otherwise
    "$1" -c 'import sys; assert sys.version_info >= (3, 12); print("%d.%d.%d" % sys.version_info[:3])' 2>/dev/null
}

find_python() {
    if [[ -n "${IKSPH_PYTHON:-}" ]]; then
        py_ok "$IKSPH_PYTHON" >/dev/null || die "IKSPH_PYTHON=$IKSPH_PYTHON is not a working Python >= 3.12"
        echo "$IKSPH_PYTHON"; return
    fi
    local c
    for c in python3.12 python3.13 python3.14 python3; do
        if command -v "$c" >/dev/null 2>&1 && py_ok "$c" >/dev/null; then
            command -v "$c"; return
        fi
    done
    local root=""
    if command -v pyenv >/dev/null 2>&1; then root="$(pyenv root)"; fi
    for r in "$root" "${PYENV_ROOT:-}" "$HOME/.pyenv"; do
        [[ -n "$r" && -d "$r/versions" ]] || continue
        for c in "$r"/versions/3.1[2-9]*/bin/python3; do
            if [[ -x "$c" ]] && py_ok "$c" >/dev/null; then echo "$c"; return; fi
        done
    done
    die "no Python >= 3.12 found (tried \$IKSPH_PYTHON, python3.12, python3.13, python3.14, python3 on PATH and \$(pyenv root)/versions/3.12+).
  Install Python >= 3.12 with its venv module and headers, e.g.
    Debian 13 / Ubuntu 24.04:  apt-get install -y python3 python3-venv python3-dev
    Debian 12 (ships 3.11):    pyenv install 3.12   (then re-run this script)
  or point IKSPH_PYTHON at an existing python3.12 (or newer) binary."
}

need_apt() {  # install Debian packages, or say exactly what to install
    if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
        log "installing system packages: $*"
        apt-get update -qq >/dev/null
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
    else
        die "missing system packages; run as root: apt-get install -y $*"
    fi
}

check_compiler() {
    if ! command -v cc >/dev/null 2>&1 && ! command -v gcc >/dev/null 2>&1; then
        log "no C compiler (FFCx needs one to compile forms)"
        need_apt gcc libc6-dev
    fi
}

check_gmsh_libs() {
    local lib
    lib="$(ls "$VENV"/lib/libgmsh.so* 2>/dev/null | head -n1 || true)"
    [[ -n "$lib" ]] || lib="$(ls "$VENV"/lib/python3*/site-packages/gmsh*/lib/libgmsh.so* 2>/dev/null | head -n1 || true)"
    [[ -n "$lib" ]] || die "libgmsh.so not found in $VENV (gmsh wheel layout changed?)"
    local missing
    missing="$(ldd "$lib" | awk '/not found/ {print $1}' | sort -u)"
    [[ -z "$missing" ]] && return 0
    log "libgmsh needs missing libraries: $(echo $missing)"
    declare -A pkg=(
        [libGLU.so.1]=libglu1-mesa [libGL.so.1]=libgl1 [libOpenGL.so.0]=libopengl0
        [libGLX.so.0]=libglx0 [libGLdispatch.so.0]=libglvnd0 [libX11.so.6]=libx11-6
        [libXrender.so.1]=libxrender1 [libXcursor.so.1]=libxcursor1 [libXfixes.so.3]=libxfixes3
        [libXext.so.6]=libxext6 [libXft.so.2]=libxft2 [libfontconfig.so.1]=libfontconfig1
        [libXinerama.so.1]=libxinerama1 [libgomp.so.1]=libgomp1 [libfreetype.so.6]=libfreetype6
        [libz.so.1]=zlib1g [libxcb.so.1]=libxcb1 [libXau.so.6]=libxau6 [libXdmcp.so.6]=libxdmcp6
        [libexpat.so.1]=libexpat1 [libpng16.so.16]=libpng16-16
    )
    local pkgs=() so
    for so in $missing; do
        if [[ -n "${pkg[$so]:-}" ]]; then pkgs+=("${pkg[$so]}"); else
            # unknown soname: install the whole known set
            pkgs+=(libglu1-mesa libgl1 libxrender1 libxcursor1 libxfixes3 libxext6 libxft2 \
                   libfontconfig1 libxinerama1 libgomp1 libx11-6); fi
    done
    need_apt $(printf '%s\n' "${pkgs[@]}" | sort -u)
    missing="$(ldd "$lib" | awk '/not found/ {print $1}' | sort -u)"
    [[ -z "$missing" ]] || die "libgmsh still misses: $(echo $missing)"
}

verify() {
    "$VENV/bin/python" - <<'PY'
import dolfinx_solver  # noqa: F401  (must precede dolfinx)
import dolfinx, gmsh, meshio, numpy
from vtkmodules.vtkCommonCore import vtkVersion  # the reader of tests/read_with_vtk.py
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader  # noqa: F401
print("setup-python: ok: dolfinx %s, gmsh %s, meshio %s, numpy %s, vtk %s"
      % (dolfinx.__version__, gmsh.__version__, meshio.__version__, numpy.__version__,
         vtkVersion.GetVTKVersion()))
PY
}

[[ -f "$REQ" ]] || die "$REQ not found"
PY="$(find_python)"
PYVER="$(py_ok "$PY")"
WANT="v$SETUP_VERSION py$PYVER $(sha256sum "$REQ" | cut -d' ' -f1)"

PTH_NAME="iksph_fenics_ref.pth"  # puts the repo root on sys.path: python -m fenics_ref from anywhere
if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$WANT" && -x "$VENV/bin/python" ]] \
   && compgen -G "$VENV/lib/python*/site-packages/$PTH_NAME" >/dev/null; then
    log "up to date ($VENV, Python $PYVER)"
    exit 0
fi

log "using $PY (Python $PYVER)"
if [[ -x "$VENV/bin/python" ]] && [[ "$(py_ok "$VENV/bin/python" || true)" != "$PYVER" ]]; then
    log "removing $VENV (made with another Python)"
    rm -rf "$VENV"
fi
if [[ ! -x "$VENV/bin/python" ]]; then
    log "creating $VENV"
    "$PY" -m venv "$VENV" || die "'$PY -m venv' failed; on Debian/Ubuntu install the venv module: apt-get install -y python${PYVER%.*}-venv"
fi
log "installing pinned requirements ($REQ)"
"$VENV/bin/python" -m pip install --disable-pip-version-check -q -r "$REQ"
SITE="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
echo "$ROOT" > "$SITE/$PTH_NAME"
log "linked $ROOT into the venv ($SITE/$PTH_NAME)"
check_compiler
check_gmsh_libs
verify
echo "$WANT" > "$STAMP"
log "done; run the tests with: $VENV/bin/python -m pytest fenics_ref/tests"
