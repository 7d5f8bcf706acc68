"""Load the ``lammps`` Python module without LD_LIBRARY_PATH.

The PyPI wheel ``lammps==2025.7.22.4.0`` links ``libmpi.so.12``, which the ``mpich`` wheel
installs into ``sys.prefix/lib`` - a directory the dynamic loader does not search. Plain
``lammps.lammps()`` then fails with "libmpi.so.12: cannot open shared object file". We
preload the library with ctypes (RTLD_GLOBAL) from the plausible places before creating
an instance, so that the dependency of ``liblammps.so`` is already resolved.
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.util
import os
import site
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["LammpsUnavailable", "load_lammps", "new_lammps", "mpi_library_candidates",
           "INSTALL_HINT"]

INSTALL_HINT = "pip install 'lammps[mpi]==2025.7.22.4.0'"
MPI_SONAME = "libmpi.so.12"
REQUIRED_PACKAGES = ("GRANULAR",)

_LOADED: ModuleType | None = None
_MPI_PATH: str | None = None
_VERSION: dict[str, Any] | None = None
_SILENT = ("-log", "none", "-screen", "none", "-nocite")  # no log file, no screen output


class LammpsUnavailable(RuntimeError):
    """The LAMMPS Python module (or a library it needs) cannot be loaded."""


def mpi_library_candidates() -> list[Path]:
    """Places where the mpich wheel (or a system MPICH) may keep libmpi.so.12."""
    dirs: list[Path] = []
    for prefix in (sys.prefix, sys.base_prefix, sys.exec_prefix):
        dirs.append(Path(prefix) / "lib")
    spec = importlib.util.find_spec("mpich")
    if spec is not None and spec.submodule_search_locations:
        for loc in spec.submodule_search_locations:
            dirs.extend([Path(loc), Path(loc) / "lib"])
    try:
        site_dirs = list(site.getsitepackages())
    except AttributeError:  # pragma: no cover - some virtualenvs lack it
        site_dirs = []
    site_dirs.append(site.getusersitepackages() if hasattr(site, "getusersitepackages") else "")
    for sp in site_dirs:
        if sp:
            dirs.extend([Path(sp), Path(sp) / "mpich" / "lib", Path(sp) / "lammps.libs",
                         Path(sp).parent.parent])
    for var in ("MPI_ROOT", "MPICH_ROOT", "I_MPI_ROOT"):
        if os.environ.get(var):
            dirs.append(Path(os.environ[var]) / "lib")
    dirs.extend([Path("/usr/lib/x86_64-linux-gnu"), Path("/usr/lib64"), Path("/usr/lib")])
    seen: set[Path] = set()
    out: list[Path] = []
    for d in dirs:
        p = d / MPI_SONAME
        if p not in seen:
            seen.add(p)
            out.append(p)
    return out


def _preload_mpi() -> str | None:
    """dlopen libmpi.so.12 with RTLD_GLOBAL; return the path used (None if none worked)."""
    global _MPI_PATH
    if _MPI_PATH is not None:
        return _MPI_PATH
    # Already resolvable by the loader (LD_LIBRARY_PATH, ldconfig)?
    for cand in [*mpi_library_candidates(), Path(MPI_SONAME)]:
        if cand.name != str(cand) and not cand.is_file():
            continue
        try:
            ctypes.CDLL(str(cand), mode=ctypes.RTLD_GLOBAL)
        except OSError:
            continue
        _MPI_PATH = str(cand)
        return _MPI_PATH
    return None


def load_lammps() -> ModuleType:
    """Import and return the ``lammps`` module, with libmpi.so.12 preloaded.

    Raises :class:`LammpsUnavailable` naming what is missing and how to install it.
    """
    global _LOADED, _VERSION
    if _LOADED is not None:
        return _LOADED
    if importlib.util.find_spec("lammps") is None:
        raise LammpsUnavailable(
            f"the 'lammps' Python module is not installed in {sys.prefix}; "
            f"install it with: {INSTALL_HINT}")
    mpi = _preload_mpi()
    try:
        mod = importlib.import_module("lammps")
    except Exception as exc:  # noqa: BLE001 - report any import failure the same way
        raise LammpsUnavailable(f"importing 'lammps' failed: {exc}; reinstall with: "
                                f"{INSTALL_HINT}") from None
    # Creating an instance is what dlopens liblammps.so (and with it libmpi.so.12).
    try:
        lmp = mod.lammps(cmdargs=list(_SILENT))
    except OSError as exc:
        where = ", ".join(str(p.parent) for p in mpi_library_candidates()[:4])
        missing = MPI_SONAME if MPI_SONAME in str(exc) else "a shared library"
        raise LammpsUnavailable(
            f"the LAMMPS shared library cannot be loaded: {exc}. {missing} was "
            f"{'found at ' + mpi + ' but did not help' if mpi else 'not found in ' + where}; "
            f"install the MPI-enabled wheel with: {INSTALL_HINT}") from None
    except Exception as exc:  # noqa: BLE001
        raise LammpsUnavailable(f"starting LAMMPS failed: {exc}; reinstall with: "
                                f"{INSTALL_HINT}") from None
    try:
        missing_pk = [p for p in REQUIRED_PACKAGES if not lmp.has_package(p)]
        version = int(lmp.version())
    finally:
        lmp.close()
    if missing_pk:
        raise LammpsUnavailable(
            f"this LAMMPS build lacks the package(s) {missing_pk}; install the PyPI wheel "
            f"with: {INSTALL_HINT}")
    _VERSION = {"lammps_version": version, "lammps_module": getattr(mod, "__version__", None),
                "mpi_library": _MPI_PATH}
    _LOADED = mod
    return mod


def new_lammps(omp_threads: int = 1, extra_args: list[str] | None = None,
               comm: Any = None) -> Any:
    """A fresh, silent LAMMPS instance (``-log none -screen none``).

    With ``omp_threads > 1`` the OPENMP suffix is enabled (``-pk omp N -sf omp``);
    gran/hooke has an /omp variant, pair granular does not (docs/performance.md, LAMMPS).
    """
    mod = load_lammps()
    args = list(_SILENT)
    if omp_threads > 1:
        args += ["-pk", "omp", str(omp_threads), "-sf", "omp"]
    if extra_args:
        args += list(extra_args)
    try:
        if comm is not None:
            return mod.lammps(cmdargs=args, comm=comm)
        return mod.lammps(cmdargs=args)
    except Exception as exc:  # noqa: BLE001
        raise LammpsUnavailable(f"starting LAMMPS failed: {exc}") from None


def lammps_version() -> dict[str, Any]:
    """Version facts for Trajectory.meta (recorded by :func:`load_lammps`'s probe)."""
    load_lammps()
    assert _VERSION is not None
    return dict(_VERSION)
