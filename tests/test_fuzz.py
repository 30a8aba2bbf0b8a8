"""Hostile input, as a user would type it: every command and every file type.

Three parts, all bounded so the file runs in well under a minute:

* a generated corpus of bad command lines (numbers, sizes, YAML, encodings, output paths, arity)
  over every command: each must end with exactly one ``error: ...`` line on stderr, exit status
  2, nothing on stdout, no warning and no exception. Every case runs in this process; a
  representative share (every 32nd case, and every non-UTF-8 path) runs again as a real
  subprocess of the console entry point, where a traceback or a C-level warning would show;
* hypothesis strategies over the numbers of the fast commands: any float in any slot either
  works (exit 0, one JSON object) or is refused in one line; NaN and inf are always refused;
* hypothesis mutations of the scenario, team and vehicle schemas: a bad value is an
  ``AerotowError``, never another exception, and what is accepted holds only finite numbers.

``AEROTOW_FUZZ_SCALE=10`` multiplies the hypothesis budgets for a longer search.
"""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from aerotow.cli.main import app, main
from aerotow.errors import AerotowError

from .conftest import EXAMPLES

SRC = Path(__file__).resolve().parent.parent / "src"

POSE = ["0", "0", "1.5", "0", "0", "0"]
NORM = ["-0.2724", "-0.3054", "-0.3054"]
INV = ["inverse", "--pose", *POSE, "--normalized", *NORM]
# a valid three-robot placement (the Fig. 9(b) robots)
ROBOTS = ["-0.7521", "-0.5726", "2.4255", "0.7521", "-0.5726", "2.4255", "0", "1.1013", "2.3534"]
DIRECT = ["direct", "--robots", *ROBOTS, "--taut-only", "--samples", "16"]


def _pose_with(k: int, v: str) -> list[str]:
    p = list(POSE)
    p[k] = v
    return p


def _scenario_texts() -> dict[str, str]:
    """Scenario files with one bad field each (name: YAML text)."""
    texts: dict[str, str] = {}

    def scen(name: str, text: str) -> None:
        texts[name] = text

    scen("duration-inf", "duration: .inf\n")
    scen("duration-huge", "duration: 1e308\n")
    scen("duration-tiny", "duration: 1.0e-9\n")
    scen("duration-yes", "duration: yes\n")
    scen("thrust-cable", "configuration: {normalized: [1000, 0, 0]}\n")
    scen("thrust-vehicle", "vehicle: {f_max: 1.0}\n")
    scen("push-force-on", "disturbances: [{time: 1, force: [on, 0, 0]}]\n")
    scen("latency-inf", "rates: {latency_s: .inf}\n")
    scen("push-duration-inf", "disturbances: [{time: 1, duration: .inf, force: [1, 0, 0]}]\n")
    scen("push-duration-huge", "disturbances: [{time: 1, duration: 1e308, force: [1, 0, 0]}]\n")
    scen("push-nan", "disturbances: [{time: 1, force: [.nan, 0, 0]}]\n")
    scen("push-huge", "disturbances: [{time: 1, force: [1e308, 0, 0]}]\n")
    scen("hold-huge", "hold_s: 1e308\n")
    scen(
        "move-inf", "plan: [{pose: [0, 0, 1.5, 0, 0, 0], normalized: [0, 0, -0.9], move_s: .inf}]\n"
    )
    scen(
        "step-hold-inf",
        "plan: [{pose: [0, 0, 1.5, 0, 0, 0], normalized: [0, 0, -0.9], hold_s: .inf}]\n",
    )
    scen("noise-huge", "noise: {position_m: 1e308}\n")
    scen("wind-nan", "wind: {force: [.nan, 0, 0]}\n")
    scen("wind-inf", "wind: {gust_std: .inf}\n")
    scen("fault-99", "faults: [{robot: 99, start: 1, end: 2}]\n")
    scen("fault-end-inf", "faults: [{robot: 0, start: 1, end: .inf}]\n")
    scen("kp-att", "vehicle: {kp_att: [1.0, 2.0]}\n")
    scen("inertia", "vehicle: {inertia: 5.0}\n")
    scen("vehicle-nan", "vehicle: {mass: .nan}\n")
    scen("vehicle-key", "vehicle: {mas: 0.5}\n")
    scen("vehicle-tilt", "vehicle: {alpha_max: 2.0}\n")
    scen(
        "robots-nan",
        "configuration: {normalized: null, robots: [[.nan, 0, 2], [1, 0, 2], [0, 1, 2]]}\n",
    )
    scen("robots-count", "configuration: {normalized: null, robots: [[0, 0, 2], [1, 0, 2]]}\n")
    scen("normalized-huge", "configuration: {normalized: [1e308, 0, 0]}\n")
    scen("pose-nan", "configuration: {pose: [0, 0, .nan, 0, 0, 0]}\n")
    scen("seed-negative", "seed: -1\n")
    scen("seed-huge", "seed: 100000000000000000000000000000\n")
    scen("timestep-inf", "physics: {timestep: .inf}\n")
    scen("mismatch-huge", "mismatch: {payload_mass_factor: 1e308}\n")
    scen("team-missing", "team: no-such-team.yaml\n")
    scen("team-binary", "team: team-binary.yaml\n")
    scen("team-square-normalized", f"team: {EXAMPLES / 'square.yaml'}\n")
    return texts


SCENARIOS = _scenario_texts()
#: Files every YAML-reading type gets: encodings, bombs and odd documents.
COMMON = ("binary", "latin1", "utf16", "deep", "bomb", "bigint", "recursive", "list", "empty")


def _write_files(d: Path) -> None:
    """Bad input files of every type: team, scenario, robots (text), vehicle overrides."""
    team_ok = yaml.safe_load((EXAMPLES / "square.yaml").read_text())
    enc = {
        "binary": bytes(range(256)) * 4,
        "latin1": "name: caf\xe9\npayload: {mass: 1}\n".encode("latin-1"),
        "utf16": "name: x\npayload: {mass: 1}\n".encode("utf-16"),
    }
    for kind in ("team", "scenario", "robots"):
        for name, data in enc.items():
            (d / f"{kind}-{name}.yaml").write_bytes(data)
    deep = "a: " + "[" * 10_000 + "]" * 10_000 + "\n"
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 10) + "]\n"
        for i in range(8)
    )
    for kind in ("team", "scenario"):
        (d / f"{kind}-deep.yaml").write_text(deep)
        (d / f"{kind}-bomb.yaml").write_text(bomb)
        (d / f"{kind}-bigint.yaml").write_text("name: " + "9" * 5000 + "\n")
        (d / f"{kind}-recursive.yaml").write_text("a: &a [*a]\n")
        (d / f"{kind}-list.yaml").write_text("- 1\n- 2\n")
        (d / f"{kind}-empty.yaml").write_text("")

    def team(name: str, **payload) -> None:
        t = json.loads(json.dumps(team_ok))
        t["payload"].update(payload)
        (d / f"team-{name}.yaml").write_text(yaml.safe_dump(t))

    att = team_ok["payload"]["attachments"]
    team("scaled", attachments=[[1e200 * v for v in p] for p in att])
    team("duplicate", attachments=[att[0], att[1], att[1], att[3]])
    team("nan", attachments=[[math.nan, 0, 0], *att[1:]])
    points = ", ".join(f"[{math.cos(k):.6f}, {math.sin(k):.6f}, 0]" for k in range(100_000))
    (d / "team-huge-n.yaml").write_text(f"payload: {{mass: 1, attachments: [{points}]}}\n")
    (d / "team-many.yaml").write_text(
        "payload: {mass: 1, attachments: ["
        + ", ".join(f"[{math.cos(k / 2e3):.9f}, {math.sin(k / 2e3):.9f}, 0]" for k in range(2000))
        + "]}\n"
    )
    for name, text in SCENARIOS.items():
        (d / f"scenario-{name}.yaml").write_text(text)
    team("mass", mass=-1.0)
    team("mass-yes", mass=True)
    team("inertia", inertia=5.0)
    (d / "team-cables.yaml").write_text(
        yaml.safe_dump({**team_ok, "cables": {"length": [1.0, 1.0]}})
    )

    (d / "robots-two.txt").write_text("0 0 1\n1 0 1\n0 1\n")
    (d / "robots-nan.txt").write_text("0 0 1\n1 0 nan\n0 1 1\n")
    (d / "robots-huge.txt").write_text("0 0 1\n1 0 1e308\n0 1 1\n")
    (d / "robots-empty.txt").write_text("# nothing\n")
    (d / "robots-many.txt").write_text("0 0 1\n" * 100_000)
    (d / "robots-words.txt").write_text("a b c\n")
    (d / "afile").write_text("x")
    (d / "adir").mkdir()


def _corpus() -> list[tuple[str, list[str]]]:
    """(case id, argv) with {d} for the folder of bad files."""
    c: list[tuple[str, list[str]]] = []

    def add(name: str, *argv: str) -> None:
        c.append((name, list(argv)))

    # numbers: NaN, inf, huge, negative, zero, where they make no sense
    for v in ("nan", "inf", "-inf", "1e308"):
        for k in range(6):
            add(
                f"inverse-pose{k}-{v}",
                "inverse",
                "--pose",
                *_pose_with(k, v),
                "--normalized",
                *NORM,
            )
        add(f"inverse-normalized-{v}", "inverse", "--pose", *POSE, "--normalized", v, "0", "0")
        add(f"workspace-pose-{v}", "workspace", "--grid", "5", "--pose", *_pose_with(2, v))
        add(f"choose-pose-{v}", "choose", "--grid", "5", "--pose", *_pose_with(4, v))
        add(f"direct-robots-{v}", "direct", "--robots", *ROBOTS[:8], v)
        add(f"direct-design-{v}", *DIRECT, "--design", *_pose_with(0, v))
        add(f"simulate-duration-{v}", "simulate", "hover", "--out", "{d}/o", "--duration", v)
    for v in ("nan", "inf", "1e308", "-5"):
        add(f"inverse-minsep-{v}", *INV, "--min-separation", v)
        add(f"workspace-minsep-{v}", "workspace", "--grid", "5", "--min-separation", v)
        add(f"choose-minsep-{v}", "choose", "--grid", "5", "--min-separation", v)
        add(f"inverse-lambda-{v}", *INV, "--lambda-max", v)
        add(f"workspace-frac-{v}", "workspace", "--grid", "5", "--lambda-max-frac", v)
    for v in ("nan", "2", "0", "-1"):
        add(f"inverse-max-angle-{v}", "inverse", "--pose", *POSE, "--allocate", "--max-angle", v)
    add("inverse-lambda-min", *INV, "--lambda-min", "5", "--lambda-max", "1")
    add("inverse-objective", "inverse", "--pose", *POSE, "--allocate", "--objective", "fast")
    add("inverse-flip", "inverse", "--pose", *_pose_with(3, "1.7"), "--normalized", *NORM)
    add("simulate-duration-0", "simulate", "hover", "--out", "{d}/o", "--duration", "0")
    add("simulate-duration-neg", "simulate", "hover", "--out", "{d}/o", "--duration", "-1")
    add("simulate-duration-tiny", "simulate", "hover", "--out", "{d}/o", "--duration", "1e-9")
    add("simulate-seed-neg", "simulate", "hover", "--out", "{d}/o", "--seed", "-1")
    add("simulate-seeds-0", "simulate", "hover", "--out", "{d}/o", "--seeds", "0")
    add("simulate-seeds-huge", "simulate", "hover", "--out", "{d}/o", "--seeds", "1000000000")
    add(
        "simulate-workers-0",
        "simulate",
        "hover",
        "--out",
        "{d}/o",
        "--seeds",
        "2",
        "--workers",
        "0",
    )
    add("direct-seed-neg", *DIRECT, "--seed", "-1")
    add("workspace-range-huge", "workspace", "--grid", "11", "--range", "-1e308", "1e308")
    add("workspace-range-nan", "workspace", "--grid", "11", "--range", "nan", "1")
    add("workspace-range-empty", "workspace", "--grid", "11", "--range", "1", "1")
    add("workspace-method", "workspace", "--grid", "5", "--method", "fast")
    # sizes beyond the machine
    for g in ("100000", "2147483648", "1", "0", "-3"):
        add(f"workspace-grid-{g}", "workspace", "--grid", g)
        add(f"demo-grid-{g}", "demo", "--out", "{d}/demo", "--grid", g)
        add(f"choose-grid-{g}", "choose", "--grid", g)
    # beyond this machine's memory though within the index limit (the numpy reference needs
    # 49 bytes a point): the smallest such grid, where there is one
    from aerotow.errors import memory_budget
    from aerotow.statics.workspace import BYTES_PER_POINT, MAX_GRID

    per_point = BYTES_PER_POINT["numpy"]
    over = [g for g in (600, 800, 1000, 1200, MAX_GRID) if g**3 * per_point > memory_budget()]
    if over:
        add("workspace-grid-numpy", "workspace", "--grid", str(over[0]), "--method", "numpy")
    for s in ("2147483648", "7", "0", "-5"):
        add(f"direct-samples-{s}", "direct", "--robots", *ROBOTS, "--samples", s)
    # arity of options that take several numbers
    add("pose-five", "inverse", "--pose", "0", "0", "1", "0", "-0.2", "--normalized", *NORM)
    add("pose-seven", "inverse", "--pose", *POSE, "-0.5", "--normalized", *NORM)
    add("pose-last-five", "workspace", "--grid", "5", "--pose", "0", "0", "1", "0", "0")
    add("normalized-two", "inverse", "--pose", *POSE, "--normalized", "0", "-0.9")
    add("robots-eight", "direct", "--robots", *ROBOTS[:8])
    add("range-one", "workspace", "--range", "1")
    add("design-five", *DIRECT, "--design", *POSE[:5])
    # files of every type: team (--payload, scenario team:), scenario, robots
    for name in (
        *COMMON,
        "scaled",
        "duplicate",
        "nan",
        "huge-n",
        "many",
        "mass",
        "inertia",
        "mass-yes",
        "cables",
    ):
        add(f"team-{name}", *INV, "--payload", f"{{d}}/team-{name}.yaml")
    for name in ("binary", "latin1", "utf16", "duplicate", "scaled", "huge-n"):
        add(
            f"team-{name}-workspace",
            "workspace",
            "--grid",
            "5",
            "--payload",
            f"{{d}}/team-{name}.yaml",
        )
        add(f"team-{name}-direct", *DIRECT, "--payload", f"{{d}}/team-{name}.yaml")
    add("team-missing", *INV, "--payload", "{d}/no-such.yaml")
    add("team-directory", *INV, "--payload", "{d}/adir")
    for name in [*COMMON, *SCENARIOS]:
        add(f"scenario-{name}", "simulate", f"{{d}}/scenario-{name}.yaml", "--out", "{d}/o")
    add("scenario-directory", "simulate", "{d}/adir", "--out", "{d}/o")
    add("scenario-missing", "simulate", "no-such-scenario", "--out", "{d}/o")
    add("scenarios-show-missing", "scenarios", "show", "no-such-scenario")
    for name in ("binary", "latin1", "utf16"):
        add(f"robots-{name}", "direct", "--robots-file", f"{{d}}/robots-{name}.yaml")
    for name in ("two", "nan", "huge", "empty", "many", "words"):
        add(f"robots-{name}", "direct", "--robots-file", f"{{d}}/robots-{name}.txt")
    add("robots-missing", "direct", "--robots-file", "{d}/no-such.txt")
    # output paths
    long = "x" * 300
    for opt in ("--out", "--plot"):
        ws = ["workspace", "--grid", "5", opt]
        add(f"workspace{opt}-dot", *ws, ".")
        add(f"workspace{opt}-empty", *ws, "")
        add(f"workspace{opt}-dir", *ws, "{d}/adir")
        add(f"workspace{opt}-under-file", *ws, "{d}/afile/m.npz")
        add(f"workspace{opt}-long", *ws, f"{{d}}/{long}.npz")
        add(f"workspace{opt}-not-utf8", *ws, "{d}/\udcff\udcfe.npz")
        add(f"workspace{opt}-device", *ws, "/dev/null")
    add(
        "workspace-out-missing-root-file",
        "workspace",
        "--grid",
        "5",
        "--out",
        "/etc/passwd/x/m.npz",
    )
    for opt in ("--plot", "--table"):
        add(f"direct{opt}-dir", *DIRECT, opt, "{d}/adir")
        add(f"direct{opt}-empty", *DIRECT, opt, "")
    add("simulate-out-file", "simulate", "hover", "--out", "{d}/afile")
    add("simulate-out-under-file", "simulate", "hover", "--out", "{d}/afile/run")
    add("simulate-out-long", "simulate", "hover", "--out", f"{{d}}/{long}")
    add("simulate-out-not-utf8", "simulate", "hover", "--out", "{d}/\udcff")
    # a file system that refuses new files whoever asks (root included): /proc
    add("workspace-out-proc", "workspace", "--grid", "5", "--out", "/proc/aerotow-map.npz")
    add("simulate-out-proc", "simulate", "hover", "--out", "/proc/aerotow-run")
    add("demo-out-proc", "demo", "--out", "/proc/aerotow-demo")
    add("demo-out-file", "demo", "--out", "{d}/afile")
    add("demo-out-under-file", "demo", "--out", "{d}/afile/demo")
    # the command line itself
    add("unknown-command", "fly")
    add("unknown-option", "workspace", "--gird", "5")
    add("missing-out", "simulate", "hover")
    add("grid-word", "workspace", "--grid", "many")
    return c


CORPUS = _corpus()
#: Multiplies every hypothesis budget (CI: 1; AEROTOW_FUZZ_SCALE=10 for a longer local search).
SCALE = max(1, int(os.environ.get("AEROTOW_FUZZ_SCALE", "1")))


@pytest.fixture(scope="module")
def bad_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("bad")
    _write_files(d)
    return d


def _argv(argv: list[str], d: Path) -> list[str]:
    return [a.replace("{d}", str(d)) for a in argv]


def run_here(argv: list[str]) -> tuple[int, str, str, list[str]]:
    """main() in this process: exit status, stdout, stderr and the warnings it raised. An
    exception escaping main() fails the calling test with its traceback."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, redirect_stdout(out), redirect_stderr(err):
        warnings.simplefilter("always")
        code = main(argv)
    return code, out.getvalue(), err.getvalue(), [str(w.message) for w in caught]


def _one_line_refusal(code: int, out: str, err: str, warned: list[str], case: str) -> None:
    assert code == 2, f"{case}: accepted (exit {code}); stderr: {err[-300:]!r}"
    assert out == "", f"{case}: wrote to stdout: {out[:200]!r}"
    assert err.startswith("error: ") and err.count("\n") == 1, f"{case}: {err[-600:]!r}"
    assert "Traceback" not in err and not warned, f"{case}: warnings {warned}"


@pytest.mark.parametrize(("case", "argv"), CORPUS, ids=[c for c, _ in CORPUS])
def test_bad_input_refused_in_one_line(bad_dir, case, argv):
    code, out, err, warned = run_here(_argv(argv, bad_dir))
    _one_line_refusal(code, out, err, warned, case)
    assert len(err) < 400, f"{case}: error line of {len(err)} characters"


def test_corpus_covers_every_command():
    """Every registered command appears in the corpus or is a group whose commands do."""
    import typer

    def leaves(cmd, prefix=()):
        subs = getattr(cmd, "commands", None)
        if not isinstance(subs, dict):
            return [prefix]
        return [leaf for name, sub in subs.items() for leaf in leaves(sub, (*prefix, name))]

    commands = leaves(typer.main.get_command(app))
    covered = {tuple(argv[: len(cmd)]) for _, argv in CORPUS for cmd in commands}
    # commands added later by other modules are at least fuzzed by the generic cases below
    core = {("inverse",), ("workspace",), ("direct",), ("simulate",), ("choose",), ("demo",)}
    assert core <= covered
    assert len(CORPUS) > 200


def test_every_command_refuses_unknown_options_and_bad_numbers(bad_dir):
    """Generic cases for every command (those registered later too): an unknown option, and
    every numeric option given NaN, are refused in one line; --help works."""
    import typer

    def leaves(cmd, prefix=()):
        subs = getattr(cmd, "commands", None)
        if not isinstance(subs, dict):
            return [(prefix, cmd)]
        return [leaf for name, sub in subs.items() for leaf in leaves(sub, (*prefix, name))]

    for path, cmd in leaves(typer.main.get_command(app)):
        code, out, _, _ = run_here([*path, "--help"])
        assert code == 0 and "Usage" in out, path
        code, out, err, warned = run_here([*path, "--no-such-option"])
        _one_line_refusal(code, out, err, warned, " ".join(path))
        needs = [p for p in cmd.params if p.param_type_name == "argument" and p.required]
        if needs:
            continue  # positional arguments: covered by the corpus above
        for p in cmd.params:
            if p.param_type_name != "option" or not _takes_floats(p):
                continue
            argv = [*path, p.opts[0], *(["nan"] * p.nargs)]
            if path == ("inverse",) and p.opts[0] != "--pose":
                argv += ["--pose", *POSE]
            code, out, err, warned = run_here(argv)
            _one_line_refusal(code, out, err, warned, " ".join(argv))


def _takes_floats(p) -> bool:
    import typing

    ann = getattr(getattr(p, "type_descriptor", None), "annotation", None)
    args = {ann, *typing.get_args(ann)}
    return float in args or any(float in typing.get_args(a) for a in args)


def test_no_arguments_prints_the_help():
    code, out, err, _ = run_here([])
    assert code == 0 and out.startswith("Usage: aerotow") and "inverse" in out and err == ""
    assert out.count("\n") > 10  # the help as --help prints it, not squashed into one line


def _subprocess_cases() -> list[tuple[str, list[str]]]:
    share = [c for k, c in enumerate(CORPUS) if k % 32 == 0]
    return share + [c for c in CORPUS if "not-utf8" in c[0] and c not in share]


def test_bad_input_as_a_subprocess(bad_dir):
    """The console entry point as a user runs it: exactly one stderr line, no traceback, no
    warning from numpy or MuJoCo printed before it, exit 2."""
    env = {**os.environ, "PYTHONPATH": str(SRC), "PYTHONWARNINGS": "default"}
    cases = _subprocess_cases()

    def one(case):
        name, argv = case
        args = [os.fsencode(a) for a in _argv(argv, bad_dir)]
        p = subprocess.run(
            [sys.executable, "-m", "aerotow.cli.main", *args],
            capture_output=True,
            env=env,
            timeout=120,
        )
        return (
            name,
            p.returncode,
            p.stdout.decode(errors="replace"),
            p.stderr.decode(errors="replace"),
        )

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(one, cases))
    assert len(results) >= 9
    for name, code, out, err in results:
        _one_line_refusal(code, out, err, [], name)


# ---- hypothesis: numbers in every slot of the fast commands ----------------------------------

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, 1e-300, 1e6, 1e3, -1.0, 0.5, 3.0]),
    st.floats(-3, 3),
)


def _text(v: float) -> str:
    return repr(float(v))


@settings(max_examples=100 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    pose=st.lists(NUMBERS, min_size=6, max_size=6),
    norm=st.lists(NUMBERS, min_size=3, max_size=3),
    extra=st.sampled_from(["--lambda-max", "--min-separation", "--lambda-max-frac", None]),
    value=NUMBERS,
)
def test_inverse_numbers(pose, norm, extra, value):
    argv = ["inverse", "--pose", *map(_text, pose), "--normalized", *map(_text, norm), "--json"]
    if extra:
        argv += [extra, _text(value)]
    code, out, err, warned = run_here(argv)
    assert not warned, (argv, warned)
    nonfinite = not all(math.isfinite(v) for v in [*pose, *norm, *([value] if extra else [])])
    if code == 0:
        assert not nonfinite, f"accepted {argv}"
        d = json.loads(out)
        assert all(math.isfinite(t) for t in d["tensions"]) and d["residual"] < 1e-6
    else:
        _one_line_refusal(code, out, err, warned, " ".join(argv))


@settings(max_examples=60 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    pose=st.lists(NUMBERS, min_size=6, max_size=6),
    lo=NUMBERS,
    hi=NUMBERS,
    frac=NUMBERS,
    sep=NUMBERS,
    grid=st.one_of(st.integers(-5, 7), st.sampled_from([10**6, 2**31, 2**63])),
)
def test_workspace_numbers(pose, lo, hi, frac, sep, grid):
    argv = ["workspace", "--pose", *map(_text, pose), "--range", _text(lo), _text(hi)]
    argv += ["--lambda-max-frac", _text(frac), "--min-separation", _text(sep)]
    argv += ["--grid", str(grid), "--json"]
    code, out, err, warned = run_here(argv)
    assert not warned, (argv, warned)
    if code == 0:
        assert all(math.isfinite(v) for v in [*pose, lo, hi, frac, sep]), f"accepted {argv}"
        d = json.loads(out)
        assert d["points"] == grid**3 and 0 <= d["valid_fraction"] <= 1
    else:
        _one_line_refusal(code, out, err, warned, " ".join(argv))


# ---- hypothesis: mutations of every file schema ----------------------------------------------

LEAVES = st.one_of(
    NUMBERS,
    st.integers(min_value=-(2**70), max_value=2**70),
    st.text(max_size=8),
    st.none(),
    st.booleans(),
    st.lists(NUMBERS, max_size=4),
    st.lists(st.lists(NUMBERS, min_size=3, max_size=3), max_size=4),
    st.dictionaries(st.text(max_size=5), NUMBERS, max_size=2),
)


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for k, v in enumerate(obj):
            yield from _paths(v, (*prefix, k))


def _mutate(base, path, value):
    obj = json.loads(json.dumps(base))
    if not path:
        return value
    node = obj
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return obj


def _finite_everywhere(obj) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_finite_everywhere(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return all(_finite_everywhere(v) for v in obj)
    return True


def _scenario_base() -> dict:
    from aerotow.sim.scenario import load_scenario

    sc = load_scenario("pose-sequence").model_dump()
    sc["faults"] = [{"robot": 1, "start": 1.0, "end": 2.0, "thrust_scale": 0.0}]
    sc["disturbances"] = [{"time": 1.0, "duration": 0.1, "force": [1.0, 0.0, 0.0]}]
    sc["vehicle"] = {"mass": 0.5, "kp_att": [1.4, 1.4, 0.05]}
    return sc


SCENARIO = _scenario_base()
SCENARIO_PATHS = list(_paths(SCENARIO))
TEAM = yaml.safe_load((EXAMPLES / "triangle-offset.yaml").read_text())
TEAM_PATHS = list(_paths(TEAM))


@settings(max_examples=200 * SCALE, deadline=None)
@given(path=st.sampled_from(SCENARIO_PATHS), value=LEAVES)
@example(path=("rates", "mocap_hz"), value=5e-324)  # found: the period's step count overflowed
@example(path=("rates", "log_hz"), value=1e-300)
def test_scenario_schema_mutations(path, value):
    from aerotow.sim.scenario import check_scenario_team, scenario_from_dict

    data = _mutate(SCENARIO, path, value)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            sc = scenario_from_dict(data, "fuzz.yaml")
            check_scenario_team(sc, source="fuzz.yaml")
        except AerotowError as err:
            assert "\n" not in str(err) and str(err).startswith("fuzz.yaml")
            return
    dumped = sc.model_dump()
    assert _finite_everywhere(dumped), (path, value)
    assert 0 < sc.duration <= 86_400 and all(f.robot < 3 for f in sc.faults)
    from aerotow.vehicle.params import load_quadrotor

    load_quadrotor(**sc.vehicle)  # accepted overrides build a vehicle


@settings(max_examples=120 * SCALE, deadline=None)
@given(path=st.sampled_from(TEAM_PATHS), value=LEAVES)
def test_team_schema_mutations(path, value):
    import numpy as np

    from aerotow.model import team_from_dict
    from aerotow.statics import tensions_from_positions

    data = _mutate(TEAM, path, value)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            team = team_from_dict(data, "team.yaml")
        except AerotowError as err:
            assert "\n" not in str(err) and str(err).startswith("team.yaml")
            return
        p = team.payload
        assert np.all(np.isfinite(p.attachments)) and np.isfinite(p.inertia).all()
        assert np.all(np.linalg.eigvalsh(p.inertia) > 0) and p.mass > 0
        assert np.all(team.cable_lengths > 0)
        # an accepted team supports the statics: the level payload hanging under vertical cables
        pos = np.array([0.0, 0.0, 2.0])
        robots = pos + (p.attachments - p.com) + team.cable_lengths[:, None] * [0, 0, 1]
        att = pos + (p.attachments - p.com)
        lam, _ = tensions_from_positions(robots, att, pos, p.mass, team.gravity)
        assert np.all(np.isfinite(lam))


@settings(max_examples=150 * SCALE, deadline=None)
@given(
    key=st.sampled_from(
        ["mass", "inertia", "f_max", "alpha_max", "kp_att", "kv_att", "radius", "motor_tau", "x"]
    ),
    value=LEAVES,
)
def test_vehicle_override_mutations(key, value):
    import numpy as np

    from aerotow.vehicle.params import load_quadrotor

    try:
        v = load_quadrotor(**{key: value})
    except AerotowError as err:
        assert "\n" not in str(err) and "vehicle" in str(err)
        return
    got = np.asarray(getattr(v, key), dtype=float)
    assert np.all(np.isfinite(got)) and (key == "motor_tau" or np.all(got > 0))
    assert np.shape(got) == np.shape(np.asarray(getattr(load_quadrotor(), key), dtype=float))


# ---- the promises around the refusals --------------------------------------------------------


def test_every_command_has_json():
    """The README's promise: every command has --json and prints exactly one JSON object."""
    import typer

    from aerotow.sim.scenario import builtin_names, load_scenario

    def leaves(cmd, prefix=()):
        subs = getattr(cmd, "commands", None)
        if not isinstance(subs, dict):
            return [(prefix, cmd)]
        return [leaf for name, sub in subs.items() for leaf in leaves(sub, (*prefix, name))]

    for path, cmd in leaves(typer.main.get_command(app)):
        assert any("--json" in p.opts for p in cmd.params), f"{' '.join(path)} has no --json"
    code, out, _, _ = run_here(["scenarios", "list", "--json"])
    listed = json.loads(out)["scenarios"]
    assert code == 0 and sorted(listed) == builtin_names() and all(listed.values())
    code, out, _, _ = run_here(["scenarios", "show", "free-oscillation", "--json"])
    assert code == 0 and json.loads(out) == load_scenario("free-oscillation").model_dump()


def test_writers_turn_os_errors_into_one_line(tmp_path):
    """The Python API's writers: a directory in the way, a parent that is a file, a name too
    long: one AerotowError line naming the path, and no temporary file left behind."""
    from aerotow.io import atomic_write
    from aerotow.model import Pose, paper_team
    from aerotow.statics import Limits, workspace_map

    (tmp_path / "afile").write_text("x")
    (tmp_path / "adir").mkdir()
    for target in (tmp_path / "adir", tmp_path / "afile" / "x.json", tmp_path / ("y" * 300)):
        with pytest.raises(AerotowError, match="cannot write") as err:
            atomic_write(target, lambda f: f.write(b"{}"))
        assert "\n" not in str(err.value) and "Traceback" not in str(err.value)
    team = paper_team()
    wmap = workspace_map(team, Pose.from_euler([0, 0, 1.5], 0, 0, 0), Limits.fig9(team), grid=5)
    with pytest.raises(AerotowError, match="adir"):
        wmap.save(tmp_path / "adir")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "afile"]
    assert list((tmp_path / "adir").iterdir()) == []
