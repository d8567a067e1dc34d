"""No library function takes more than 12 positional parameters.

Every module of the installed ``rackdyn`` package is imported (as tests/test_layering.py
walks them) and every function written in its source -- module functions, methods, static
and class methods, and numba dispatchers through their ``py_func`` -- is inspected. Long
argument lists travel as typed structures instead (e.g. rackdyn.rom.dynamics.compiled.
Vehicle, Contact, MeshTable, Record, Steps). Constructors that ``dataclasses`` generates
(their source is not the module's file) are records with named, typed fields, not argument
lists, and are not counted.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import rackdyn

LIMIT = 12
PACKAGES = ("meshes", "fem", "rom", "validation")


def _module_names() -> list[str]:
    names = ["rackdyn"]
    for info in pkgutil.walk_packages(rackdyn.__path__, "rackdyn."):
        names.append(info.name)
    for pkg in PACKAGES:  # mapped into the namespace: walked from their own paths
        top = importlib.import_module(f"rackdyn.{pkg}")
        names.append(top.__name__)
        names += [i.name for i in pkgutil.walk_packages(top.__path__, f"{top.__name__}.")]
    return sorted(set(names))


def _functions(module):
    """(qualified name, plain function) of everything defined in ``module``'s source."""
    source = getattr(module, "__file__", None)
    for name, obj in vars(module).items():
        candidates = []
        if hasattr(obj, "py_func"):  # a numba dispatcher
            candidates.append((name, obj.py_func))
        elif inspect.isfunction(obj):
            candidates.append((name, obj))
        elif inspect.isclass(obj) and obj.__module__ == module.__name__:
            for attr, member in vars(obj).items():
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if hasattr(member, "py_func"):
                    member = member.py_func
                if inspect.isfunction(member):
                    candidates.append((f"{name}.{attr}", member))
        for qual, fn in candidates:
            if fn.__module__ == module.__name__ and fn.__code__.co_filename == source:
                yield qual, fn


def _positional(fn) -> int:
    params = [p for p in inspect.signature(fn).parameters.values()
              if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if params and params[0].name in ("self", "cls"):
        params = params[1:]
    return len(params)


def test_the_walk_finds_the_compiled_kernels():
    """The walk sees numba dispatchers (the time loops) and methods, so the limit below is
    checked on them."""
    found = {f"{m}.{q}": fn for m in _module_names()
             for q, fn in _functions(importlib.import_module(m))}
    assert "rackdyn.rom.dynamics.compiled.zhai_steps" in found
    assert "rackdyn.rom.dynamics.compiled_flexible.flexible_steps" in found
    assert "rackdyn.rom.dynamics.kernel.BatchKernel.vehicle" in found
    # state prev offsets run rec veh con mesh trk ts cp fz (fz: the F_0 per step)
    assert _positional(found["rackdyn.rom.dynamics.compiled_flexible.flexible_steps"]) == 12


def test_no_library_function_takes_more_than_12_positional_parameters():
    long = []
    for name in _module_names():
        module = importlib.import_module(name)
        for qual, fn in _functions(module):
            n = _positional(fn)
            if n > LIMIT:
                long.append(f"{name}.{qual} ({n})")
    assert not long, f"more than {LIMIT} positional parameters: {', '.join(long)}"
