"""Input and output at the edge: text files read with one-line errors (missing, not UTF-8, too
large), YAML parsed with limits on depth, size and alias expansion before any object is built,
pydantic's strict base and vector types shared by every schema, output paths checked before work
starts, and files written atomically (a temporary file beside the target, renamed into place, so
an interrupted write never leaves a half-written file)."""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import tempfile
import threading
import typing
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Annotated, Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from aerotow.errors import AerotowError, fmt
from aerotow.limits import MAX_COMPONENT

Component = Annotated[float, Field(ge=-MAX_COMPONENT, le=MAX_COMPONENT)]
Vec3 = Annotated[list[Component], Field(min_length=3, max_length=3)]
Vec6 = Annotated[list[Component], Field(min_length=6, max_length=6)]

#: Largest input file read, bytes (a team of the largest size, 1000 robots, is about 40 kB).
MAX_TEXT_BYTES = 1 << 20
#: Deepest nesting of YAML collections (every schema here needs fewer than 8 levels).
MAX_YAML_DEPTH = 64
#: Most YAML nodes after expanding every alias (guards against "billion laughs" documents).
MAX_YAML_NODES = 1_000_000


#: libyaml's parser and composer where installed (far faster than PyYAML's Python ones: bench/io.py
#: and the README's benchmark table); objects are built by PyYAML's safe constructor.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _allows_bool(annotation: Any) -> bool:
    if annotation is bool or annotation is Any:
        return True
    return any(_allows_bool(a) for a in typing.get_args(annotation))


def _holds_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    return isinstance(value, (list, tuple)) and any(_holds_bool(v) for v in value)


_M = TypeVar("_M", bound=BaseModel)


class Strict(BaseModel):
    """Base of every schema: unknown keys are errors (a typo never passes silently), NaN or
    infinite numbers are refused, and so are yes/no values where a number is expected (YAML reads
    ``yes``, ``on`` and ``true`` as booleans, which pydantic would take as 1)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_booleans_for_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, info in cls.model_fields.items():
                value = data.get(name)
                if _holds_bool(value) and not _allows_bool(info.annotation):
                    raise ValueError(
                        f"{name} = {value!r}: a yes/no value is not accepted here (YAML reads "
                        "yes, no, on, off, true and false so)"
                    )
        return data


#: Largest JSON file read (a summary of a day-long run with a snap every second is about 10 MB).
MAX_JSON_BYTES = 64 << 20


def read_json_object(path: str | Path, what: str = "JSON file") -> dict:
    """The JSON object in ``path``; missing, unreadable, oversized, not UTF-8, not JSON, or not an
    object: one ``AerotowError`` line naming the file."""
    import json

    path = Path(path)
    where = shown_path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_JSON_BYTES + 1)
    except OSError as err:
        raise AerotowError(f"{where}: cannot read {what}: {err.strerror}") from None
    if len(data) > MAX_JSON_BYTES:
        raise AerotowError(f"{where}: {what} larger than {MAX_JSON_BYTES >> 20} MiB (the limit)")
    try:
        obj = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as err:
        raise AerotowError(
            f"{where}: {what} is not UTF-8 text (byte at offset {err.start})"
        ) from None
    except (ValueError, RecursionError) as err:
        reason = " ".join(str(err).split())[:120]
        raise AerotowError(f"{where}: {what} is not readable JSON ({reason})") from None
    if not isinstance(obj, dict):
        raise AerotowError(f"{where}: {what} must hold a JSON object, not {type(obj).__name__}")
    return obj


def read_text(path: str | Path, what: str = "file") -> str:
    """The UTF-8 text of ``path``; a missing, unreadable, binary, oversized or non-UTF-8 file is
    one ``AerotowError`` line naming the path."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_TEXT_BYTES + 1)
    except OSError as err:
        raise AerotowError(f"{shown_path(path)}: cannot read {what}: {err.strerror}") from None
    except ValueError as err:  # a NUL byte in the name
        raise AerotowError(f"{shown_path(path)}: cannot read {what}: {err}") from None
    if len(data) > MAX_TEXT_BYTES:
        raise AerotowError(
            f"{shown_path(path)}: {what} larger than {MAX_TEXT_BYTES >> 20} MiB (the limit)"
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise AerotowError(
            f"{shown_path(path)}: {what} is not UTF-8 text (byte 0x{data[err.start]:02x} at "
            f"offset {err.start}); save it as UTF-8"
        ) from None
    if "\x00" in text:
        raise AerotowError(f"{shown_path(path)}: {what} is binary (contains NUL bytes)")
    return text.removeprefix("\ufeff")


def _yaml_error(err: yaml.YAMLError, source: str) -> AerotowError:
    mark = getattr(err, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = getattr(err, "problem", None) or getattr(err, "context", None) or "cannot parse"
    return AerotowError(f"{source}: malformed YAML{where}: {' '.join(str(problem).split())}")


def _check_depth(text: str, source: str) -> None:
    # the event parser is a state machine (no recursion), so depth is measured before the
    # recursive composer and constructor ever see the document
    depth = 0
    for event in yaml.parse(text, Loader=_LOADER):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                mark = event.start_mark
                raise AerotowError(
                    f"{source}: YAML nested deeper than {MAX_YAML_DEPTH} levels "
                    f"(line {mark.line + 1}); no aerotow file needs that"
                )
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _check_expansion(root: yaml.Node, source: str) -> None:
    # nodes an alias points to are shared in the graph; count them as often as they are used,
    # without building anything (memoised, iterative, cycles refused)
    size: dict[int, int] = {}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    active: set[int] = set()
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            active.discard(key)
            kids = _children(node)
            total = 1 + sum(size[id(k)] for k in kids)
            size[key] = total
            if total > MAX_YAML_NODES:
                raise AerotowError(
                    f"{source}: YAML expands to more than {MAX_YAML_NODES:,} nodes through its "
                    "aliases (&anchor / *alias); refused before building it"
                )
            continue
        if key in size:
            continue
        if key in active:
            raise AerotowError(f"{source}: YAML alias refers to itself (a recursive structure)")
        if isinstance(node, yaml.MappingNode):
            _check_keys(node, source)
        active.add(key)
        stack.append((node, True))
        stack.extend((k, False) for k in _children(node) if id(k) not in size)


def _check_keys(node: yaml.MappingNode, source: str) -> None:
    """A key given twice in one mapping: refused naming it (YAML would keep the last silently)."""
    seen: set[tuple[str, str]] = set()
    for k, _ in node.value:
        if not isinstance(k, yaml.ScalarNode) or k.tag == "tag:yaml.org,2002:merge":
            continue
        ident = (k.tag, k.value)
        if ident in seen:
            mark = k.start_mark
            shown = k.value if len(k.value) <= 40 else k.value[:37] + "..."
            raise AerotowError(
                f"{source}: key {shown!r} given twice in one mapping (line {mark.line + 1}); "
                "YAML would keep only the last"
            )
        seen.add(ident)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def parse_yaml(text: str, source: str) -> object:
    """yaml.safe_load with limits and a one-line error naming the file, line and column.

    Refused before any object is built: more than ``MAX_TEXT_BYTES`` of text, nesting deeper than
    ``MAX_YAML_DEPTH``, more than ``MAX_YAML_NODES`` nodes once aliases are expanded, recursive
    aliases, a key given twice in one mapping (named; YAML would keep the last silently).
    """
    if len(text) > MAX_TEXT_BYTES:
        raise AerotowError(f"{source}: YAML larger than {MAX_TEXT_BYTES >> 20} MiB (the limit)")
    try:
        _check_depth(text, source)
        root = yaml.compose(text, Loader=_LOADER)
        if root is None:
            return None
        _check_expansion(root, source)
        return yaml.SafeLoader("").construct_document(root)
    except AerotowError:
        raise
    except yaml.YAMLError as err:
        raise _yaml_error(err, source) from None
    except (ValueError, TypeError, OverflowError) as err:
        # the constructor's own refusals, e.g. an integer of more than 4300 digits
        # first clause only: Python's advice on raising its own limits is not for this user
        reason = " ".join(str(err).split(";")[0].split())
        raise AerotowError(f"{source}: cannot read a YAML value: {reason}") from None


def pydantic_message(err: ValidationError, source: str) -> str:
    """The first validation error as ``source: field.path = value: reason``."""
    first = err.errors()[0]
    msg = first["msg"].removeprefix("Value error, ")
    loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
    if (not first["loc"] and first["type"] == "value_error") or msg.startswith(f"{loc}."):
        return f"{source}: {msg}"  # a check across fields, or a nested schema, names its fields
    if first["type"] == "value_error" and " = " in msg.split(":")[0]:
        return f"{source}: {loc}.{msg}"  # a nested schema's check names the field within it
    value = first.get("input")
    try:
        shown = fmt(value) if isinstance(value, (int, float, list)) else repr(value)
    except (TypeError, ValueError, OverflowError):
        shown = repr(value)
    if len(shown) > 80:
        shown = shown[:77] + "..."
    return " ".join(f"{source}: {loc} = {shown}: {msg}".split())


def validate_mapping(model: type[_M], data: object, source: str, what: str) -> _M:
    """``model`` validated from parsed YAML ``data``; a top level that is not a mapping ("must be
    a mapping ``what``") or a validation error becomes one ``AerotowError`` line naming ``source``."""
    if not isinstance(data, dict):
        raise AerotowError(f"{source}: top level must be a mapping {what}")
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise AerotowError(pydantic_message(err, source)) from None


def builtin_yaml_names(folder: str) -> list[str]:
    """Names of the YAML files shipped in ``aerotow/data/<folder>`` (scenarios, missions, ...)."""
    from importlib import resources

    files = resources.files("aerotow.data").joinpath(folder)
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".yaml"))


def builtin_yaml_text(folder: str, kind: str, name: str) -> str:
    """The text of the built-in ``aerotow/data/<folder>/<name>.yaml``, or one error line naming the
    ``kind`` and the names there are."""
    from importlib import resources

    names = builtin_yaml_names(folder)
    if name not in names:
        raise AerotowError(f"{kind} = {name!r}: not a built-in {kind} (have: {', '.join(names)})")
    return resources.files("aerotow.data").joinpath(folder, f"{name}.yaml").read_text()


class NamedYaml(typing.NamedTuple):
    """A YAML document read by ``load_named_yaml``: its parsed data, the source its errors name,
    and the folder of its file (None for a built-in)."""

    data: object
    source: str
    folder: Path | None

    def beside(self, value: str | None) -> str | None:
        """A path named in this document, relative to the file that names it: made absolute
        against the file's folder. None, absolute paths and paths in a built-in are unchanged."""
        if value is None or self.folder is None or Path(value).is_absolute():
            return value
        return str((self.folder / value).resolve())


def load_named_yaml(name_or_path: str | Path, folder: str | None, kind: str) -> NamedYaml:
    """A built-in ``aerotow/data/<folder>/<name>.yaml`` by name, or a YAML file, parsed.

    The one loader of named-or-file YAML (scenarios, missions, campaigns, teams): a file is read
    through ``read_text`` (size, UTF-8) and parsed through ``parse_yaml`` (depth, aliases); a file
    of the same name as a built-in wins. Paths the document names are resolved with
    ``NamedYaml.beside`` (relative to the file).

    Args:
        name_or_path: a built-in name or a path.
        folder: the built-ins' folder under aerotow/data (None: files only, e.g. teams).
        kind: what the document is, for error lines ("scenario", "mission", ...).

    Returns:
        The parsed document, its source name and the file's folder.

    Raises:
        AerotowError: neither a built-in nor a readable file, or the YAML is refused.
    """
    path = Path(name_or_path)
    names = builtin_yaml_names(folder) if folder is not None else []
    if str(name_or_path) in names and not path.is_file():
        source = str(name_or_path)
        return NamedYaml(parse_yaml(builtin_yaml_text(folder, kind, source), source), source, None)
    if names and not os.path.exists(path):
        raise AerotowError(
            f"{shown_path(path)}: not a built-in {kind} ({', '.join(names)}) and no such file"
        )
    text = read_text(path, f"{kind} file")
    return NamedYaml(parse_yaml(text, str(path)), str(path), path.parent)


def shown_path(path: str | Path) -> str:
    """A path as text that prints anywhere (bytes that are not UTF-8 shown as escapes)."""
    return os.fsencode(str(path)).decode("utf-8", "backslashreplace")


def _name_limit(directory: Path) -> int:
    try:
        return os.pathconf(directory, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def check_output(path: str | Path, option: str, kind: str = "file", create: bool = False) -> Path:
    """Refuse an output path that cannot be written, before any work is done.

    kind: "file" (a file is written there; an existing directory is refused) or "dir" (a
    directory is used or created; an existing file is refused). Checks: empty name, names that
    are not UTF-8 or longer than the file system allows, a parent that is a file, a parent that
    cannot be created or written (a temporary file is made and removed there to be sure).
    create: make the directory now (kind "dir"). Returns the path.
    """
    raw = str(path)
    if raw in ("", ".") and kind == "file":
        raise AerotowError(f"{option} = {raw!r}: needs a file name")
    p = Path(raw)
    shown = shown_path(p)
    try:
        raw.encode("utf-8")
    except UnicodeEncodeError:
        raise AerotowError(f"{option} = '{shown}': the name is not valid UTF-8") from None
    if "\x00" in raw:
        raise AerotowError(f"{option} = '{shown}': the name contains a NUL byte")
    limit = _name_limit(Path("/"))
    for name in p.parts:
        if len(os.fsencode(name)) > limit:
            raise AerotowError(
                f"{option} = '{shown[:40]}'...: a name of {len(os.fsencode(name))} bytes; the file "
                f"system allows {limit}"
            )
    if os.path.lexists(p):
        if kind == "file" and p.is_dir():
            raise AerotowError(f"{option} = '{shown}': is a directory; give a file name")
        if kind == "file" and not p.is_file():
            raise AerotowError(f"{option} = '{shown}': exists and is not a regular file")
        if kind == "dir" and not p.is_dir():
            raise AerotowError(f"{option} = '{shown}': is a file; give a directory")
    ancestor = p.absolute()
    missing = []
    while not os.path.lexists(ancestor):
        missing.append(ancestor.name)
        if ancestor.parent == ancestor:
            break
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise AerotowError(
            f"{option} = '{shown}': {shown_path(ancestor)} is a file, not a directory"
        )
    target = ancestor if missing else (p.absolute().parent if kind == "file" else p)
    if not os.access(target, os.W_OK | os.X_OK):
        raise AerotowError(
            f"{option} = '{shown}': cannot write in {shown_path(target)}: permission denied"
        )
    try:
        # the file system has the last word (read-only mounts, /proc, quotas): try it
        fd, probe = tempfile.mkstemp(dir=target, prefix=".aerotow-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise AerotowError(
            f"{option} = '{shown}': cannot write in {shown_path(target)}: {err.strerror}"
        ) from None
    if kind == "dir" and create:
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise AerotowError(f"{option} = '{shown}': cannot create it: {err.strerror}") from None
    return p


def os_error_message(err: OSError, path: str | Path | None = None) -> str:
    """One line for an operating-system error on ``path``."""
    name = path if path is not None else (err.filename or "")
    reason = err.strerror or errno.errorcode.get(err.errno or 0, "") or str(err)
    return f"{shown_path(name)}: {reason}" if name != "" else reason


def _hold_signals(got: list[int]) -> dict:
    """Note Ctrl-C and SIGTERM in ``got`` instead of raising them, until ``_restore_signals``:
    raised inside ``mkstemp`` after it created the file (its last step is a Python call, where
    a handler runs), an interrupt would leave the file behind with no name to remove it by.
    Main thread only (Python runs its signal handlers there and nowhere else); returns the
    handlers replaced."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {
        sig: signal.signal(sig, lambda signum, frame: got.append(signum))
        for sig in (signal.SIGINT, signal.SIGTERM)
    }


def _restore_signals(saved: dict, got: list[int]) -> None:
    """Put the handlers back and deliver what was noted meanwhile, to them."""
    for sig, handler in saved.items():
        signal.signal(sig, handler)
    if got:
        signal.raise_signal(got[0])


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Ctrl-C and SIGTERM inside the block are held until it ends, then delivered to the
    handlers in place before (work that an interrupt must not cut in half: a cluster starting,
    a temporary file being made). Main thread only; elsewhere nothing changes."""
    got: list[int] = []
    saved = _hold_signals(got)
    try:
        yield
    finally:
        _restore_signals(saved, got)


def atomic_write(path: Path, writer: Callable, mode: str = "wb") -> Path:
    """Run ``writer(file)`` on a temporary file beside ``path``, then rename it into place.

    Operating-system errors (no such directory, permission, a directory in the way, disk full)
    become one ``AerotowError`` line naming the path.
    """
    path = Path(path)
    got: list[int] = []
    saved = _hold_signals(got)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:200]}.", suffix=".tmp")
    except OSError as err:
        _restore_signals(saved, got)
        raise AerotowError(f"cannot write {os_error_message(err, path)}") from None
    except BaseException:
        _restore_signals(saved, got)
        raise
    try:
        # back inside the clean-up: an interrupt noted while the file was made is raised here
        _restore_signals(saved, got)
        with os.fdopen(fd, mode) as f:
            writer(f)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise AerotowError(f"cannot write {os_error_message(err, path)}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
