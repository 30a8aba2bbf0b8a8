"""Kernels compiled ahead of time: numba's kernels as an extension module, loaded without numba.

A command that uses a few compiled kernels pays numba's start-up in every fresh process: its
import, its target context and its registries (which import ``scipy.linalg`` to find BLAS),
about 0.7 CPU-s before the first cached kernel runs. ``load(module)`` instead returns the
kernel module's exports from an extension module that numba's ahead-of-time compiler
(``numba.pycc``) built from the same functions, whose import takes a millisecond and imports
no numba.

A kernel module opts in with ``AOT``, a mapping of its exported functions to numba signatures
(one each; C-contiguous arrays). The extension is built on first use into ``__pycache__/aot``
beside the module (or ``$AEROTOW_AOT_DIR``, or ``~/.cache/aerotow/aot`` where that is not
writable), under a key of the kernel sources (the module and the aerotow modules it imports),
numba's, numpy's and Python's versions and the CPU, so an edit or an upgrade builds it again.
Each export is a trampoline that calls the jitted function: the kernel is compiled with its own
options (``error_model``, inlining) for the host CPU, as the JIT compiles it, and gives the
same bits (``tests/test_aot.py``). Arguments are checked and converted before the call (the
extension itself checks nothing: a wrong dtype would crash it). Functions not exported (the
parallel kernels) and every export where ahead-of-time compilation is off
(``AEROTOW_AOT=0``) or fails (no C compiler: the reason is kept beside the build) come from the
jitted module, imported on first use.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib
import importlib.machinery
import importlib.util
import json
import os
import re
import shutil
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

MANIFEST = "manifest.json"
FAILED = "failed.txt"
_IMPORT = re.compile(r"^(?:from|import)\s+(aerotow(?:\.\w+)+)", re.M)
_loaded: dict[str, Kernels] = {}


def enabled() -> bool:
    """Whether ahead-of-time kernels are used (``AEROTOW_AOT`` is not ``0``)."""
    return os.environ.get("AEROTOW_AOT", "1") != "0"


def _source(module: str) -> Path:
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        raise ImportError(f"no module named {module!r}")
    return Path(spec.origin)


def _sources(module: str) -> list[Path]:
    """The kernel module's file and those of the aerotow modules it imports, recursively."""
    seen: dict[str, Path] = {}
    todo = [module]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        try:
            path = _source(name)
        except ImportError:  # "from aerotow.x import name" where name is not a module
            continue
        seen[name] = path
        if path.suffix == ".py":
            todo += _IMPORT.findall(path.read_text())
    return [seen[k] for k in sorted(seen)]


@functools.cache
def _cpu() -> str:
    """The CPU the build is for (the JIT's target: the host): its model and feature flags."""
    with contextlib.suppress(OSError):
        text = Path("/proc/cpuinfo").read_text()
        lines = [ln for ln in text.splitlines() if ln.startswith(("model name", "flags"))]
        return "\n".join(dict.fromkeys(lines))
    import platform

    return platform.machine() + platform.processor()


@functools.cache
def key(module: str) -> str:
    """The build's key: hash of the kernel sources, numba's, numpy's, Python's versions, CPU."""
    h = hashlib.sha256()
    for path in _sources(module):
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    numba_dir = _source("numba").parent
    h.update((numba_dir / "_version.py").read_bytes())
    h.update(np.__version__.encode() + sys.version.encode() + _cpu().encode())
    return h.hexdigest()[:20]


def _root(module: str) -> Path:
    """Where builds live: $AEROTOW_AOT_DIR, else ``__pycache__/aot`` beside the module where it
    can be written, else ``~/.cache/aerotow/aot``."""
    env = os.environ.get("AEROTOW_AOT_DIR")
    if env:
        return Path(env)
    here = _source(module).parent / "__pycache__" / "aot"
    with contextlib.suppress(OSError):
        here.mkdir(parents=True, exist_ok=True)
        if os.access(here, os.W_OK):
            return here
    return Path.home() / ".cache" / "aerotow" / "aot"


def _writable(d: Path) -> bool:
    with contextlib.suppress(OSError):
        d.mkdir(parents=True, exist_ok=True)
        return os.access(d, os.W_OK)
    return False


def build_dir(module: str) -> Path:
    """Where the module's extension for this key lives."""
    return _root(module) / f"{module.rsplit('.', 1)[-1]}-{key(module)}"


def built(module: str) -> bool:
    """Whether ``load(module)`` finds its extension (or is switched off, or failed before):
    False where it would build it first."""
    if not enabled() or module in _loaded:
        return True
    d = build_dir(module)
    return (d / MANIFEST).exists() or (d.parent / (d.name + "." + FAILED)).exists()


def _ext_name(module: str) -> str:
    return "aot" + module.replace(".", "_")


def _arg_spec(t: Any) -> list:
    """A numba type as the guard's spec: ["array", dtype, ndim] | ["float"] | ["int"] | ["bool"]."""
    from numba.core import types

    if isinstance(t, types.Array):
        if t.layout != "C":
            raise TypeError(f"AOT signature: array {t} must be C-contiguous")
        return ["array", str(np.dtype(str(t.dtype))), t.ndim]
    if isinstance(t, types.Float):
        return ["float"]
    if isinstance(t, types.Boolean):
        return ["bool"]
    if isinstance(t, types.Integer):
        return ["int"]
    raise TypeError(f"AOT signature: argument type {t} is not supported")


def build(module: str) -> Path:
    """Compile the module's ``AOT`` exports into an extension module (numba.pycc; a C
    compiler); returns its directory. Built in a temporary directory and renamed into place, so
    a concurrent build or an interrupted one leaves no half-written extension."""
    from numba.core import sigutils

    final = build_dir(module)
    if (final / MANIFEST).exists():
        return final
    mod = importlib.import_module(module)
    exports: dict[str, str] = mod.AOT
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=final.name + ".", dir=final.parent))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numba.pycc's pending deprecation
            from numba.pycc import CC

            cc = CC(_ext_name(module))
            cc.output_dir = str(tmp)
            cc.target_cpu = "host"  # the JIT's target
            cc.verbose = False
            specs = {}
            for name, sig in exports.items():
                args, _ = sigutils.normalize_signature(sig)
                specs[name] = [_arg_spec(t) for t in args]
                cc.export(name, sig)(_trampoline(getattr(mod, name), len(args)))
            cc.compile()
        constants = {
            k: v
            for k, v in vars(mod).items()
            if not k.startswith("_") and type(v) in (int, float) and not isinstance(v, bool)
        }
        text = json.dumps({"module": module, "exports": specs, "constants": constants})
        (tmp / MANIFEST).write_text(text)
        try:
            os.replace(tmp, final)
        except OSError:  # another process built it first
            if not (final / MANIFEST).exists():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _remove_older(final)
    return final


def _remove_older(final: Path) -> None:
    """Remove the builds of the same module under other keys (older sources or versions) and
    their failure notes; a build in progress (a temporary directory) is left alone."""
    leaf = final.name.rsplit("-", 1)[0]
    pattern = re.compile(re.escape(leaf) + r"-[0-9a-f]{20}(\." + re.escape(FAILED) + ")?")
    for p in final.parent.iterdir():
        if p.name != final.name and pattern.fullmatch(p.name):
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)


def _trampoline(kernel: Any, nargs: int) -> Any:
    """A function of nargs arguments that calls the jitted kernel: exported in its place, so
    the kernel itself is compiled by its dispatcher, with its own options."""
    names = ", ".join(f"a{i}" for i in range(nargs))
    ns: dict[str, Any] = {"_kernel": kernel}
    exec(f"def trampoline({names}):\n    return _kernel({names})\n", ns)
    return ns["trampoline"]


def _convert(name: str, i: int, s: list, a: Any) -> Any:
    """Argument i of ``name`` as its signature's spec s wants it: an array converted to the
    C-contiguous dtype (no copy when it is already) with its number of dimensions checked, a
    scalar converted; a mismatch raises TypeError instead of reaching the extension."""
    if s[0] == "array":
        if not (
            type(a) is np.ndarray and a.dtype == s[1] and a.flags.c_contiguous and a.flags.aligned
        ):
            a = np.ascontiguousarray(a, dtype=s[1])
        if a.ndim != s[2]:
            raise TypeError(f"{name}: argument {i} has {a.ndim} dimensions, not {s[2]}")
        return a
    if s[0] == "float":
        return float(a)
    if s[0] == "int":
        return int(a)
    return bool(a)


def _checked(raw: Any, name: str, spec: list[list], trailing: tuple = ()) -> Any:
    """raw(*args, *trailing) behind a check of args against spec (``_convert``), generated for
    the exact arity: an array that is already right costs a few attribute tests (a kernel called
    per state from Python pays about what numba's own dispatch costs), anything else goes
    through ``_convert``."""
    args = [f"a{i}" for i in range(len(spec))]
    body = []
    for i, s in enumerate(spec):
        a = args[i]
        if s[0] == "array":
            body += [
                f"    f = {a}.flags if {a}.__class__ is _nd else None",
                f"    if f is None or {a}.dtype is not _dt{i} or {a}.ndim != {s[2]} "
                f"or not (f.c_contiguous and f.aligned):",
                f"        {a} = _convert(_name, {i}, _spec[{i}], {a})",
            ]
        else:
            body.append(f"    {a} = {s[0]}({a})")
    call = ", ".join([*args, "*_trailing"]) if trailing else ", ".join(args)
    src = f"def {name}({', '.join(args)}):\n" + "\n".join(body) + f"\n    return _raw({call})\n"
    ns: dict[str, Any] = {"_nd": np.ndarray, "_convert": _convert, "_name": name, "_spec": spec,
                          "_raw": raw, "_trailing": trailing}  # fmt: skip
    for i, s in enumerate(spec):
        if s[0] == "array":
            ns[f"_dt{i}"] = np.dtype(s[1])
    exec(src, ns)
    fn = ns[name]
    fn.__doc__ = f"{name} compiled ahead of time (aerotow._aot)."
    fn.aot_raw, fn.aot_spec = raw, spec
    return fn


class Bound:
    """``module.name(*lead, *trailing)``: the trailing arguments (a checker's constants) checked
    and converted once, here; a call checks only its leading ones. For a kernel that Python calls
    once per state or edge (OMPL's callbacks), where checking a dozen constant arrays each time
    cost 5 microseconds against the kernel's one. With the jitted kernel (not compiled ahead of
    time) it is the plain call. Pickles as its module, name and trailing arguments, and is bound
    again where it is loaded."""

    def __init__(self, module: str, name: str, *trailing: Any) -> None:
        self._args = (module, name, *trailing)
        fn = getattr(load(module), name)
        spec = getattr(fn, "aot_spec", None)
        if spec is None:
            self._call = functools.partial(_call_with, fn, trailing)
            return
        k = len(spec) - len(trailing)
        if k < 0:
            raise TypeError(f"{name}: takes {len(spec)} arguments, got {len(trailing)} to bind")
        fixed = tuple(_convert(name, k + i, spec[k + i], a) for i, a in enumerate(trailing))
        self._call = _checked(fn.aot_raw, name, spec[:k], fixed)

    def __call__(self, *lead: Any) -> Any:
        return self._call(*lead)

    def __reduce__(self) -> tuple:
        return (Bound, self._args)


def _call_with(fn: Any, trailing: tuple, *lead: Any) -> Any:
    return fn(*lead, *trailing)


class Kernels:
    """A kernel module's exports: compiled ahead of time where built, otherwise (and for every
    name not exported) the jitted module's, imported on first use."""

    def __init__(self, module: str, ext: Any = None, manifest: dict | None = None) -> None:
        self._module = module
        self._jit: Any = None
        self.compiled_ahead = ext is not None
        if ext is not None and manifest is not None:
            for name, spec in manifest["exports"].items():
                setattr(self, name, _checked(getattr(ext, name), name, spec))
            for name, value in manifest["constants"].items():
                setattr(self, name, value)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        if self._jit is None:
            self._jit = importlib.import_module(self._module)
        return getattr(self._jit, name)


class Lazy:
    """A kernel module's exports loaded on first use (``load``, or the jitted module itself
    where ``ahead`` is false): a module that imports it at its top imports no numba, and builds
    nothing, until a kernel is called."""

    def __init__(self, module: str, ahead: bool = True) -> None:
        self._module, self._ahead, self._src = module, ahead, None

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        if self._src is None:
            self._src = load(self._module) if self._ahead else importlib.import_module(self._module)
        return getattr(self._src, name)


def load(module: str) -> Kernels:
    """The kernel module's exports (see the module docstring), built on first use."""
    got = _loaded.get(module)
    if got is not None:
        return got
    got = Kernels(module)
    if enabled():
        try:
            d = build_dir(module)
            note = d.parent / (d.name + "." + FAILED)
            # nothing is built where nothing can be written (each run would build again)
            if not (d / MANIFEST).exists() and not note.exists() and _writable(d.parent):
                try:
                    build(module)
                except Exception as err:  # no compiler: the JIT serves, and the reason is kept
                    with contextlib.suppress(OSError):
                        note.write_text(f"{type(err).__name__}: {err}\n")
            if (d / MANIFEST).exists():
                got = _import(module, d)
        except (OSError, ImportError):
            got = Kernels(module)
    _loaded[module] = got
    return got


def _import(module: str, d: Path) -> Kernels:
    manifest = json.loads((d / MANIFEST).read_text())
    name = _ext_name(module)
    files = [p for p in d.iterdir() if p.name.startswith(name + ".") and p.suffix != ".json"]
    if not files:
        raise ImportError(f"{d}: no extension module")
    loader = importlib.machinery.ExtensionFileLoader(name, str(files[0]))
    spec = importlib.util.spec_from_file_location(name, files[0], loader=loader)
    assert spec is not None
    ext = importlib.util.module_from_spec(spec)
    loader.exec_module(ext)
    return Kernels(module, ext, manifest)
