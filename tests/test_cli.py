"""The command line: JSON contracts, physics of what it prints, and one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from aerotow.cli.main import main
from aerotow.statics import equilibrium_residual

from .conftest import EXAMPLES


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_inverse_json_is_an_equilibrium(capsys, team):
    code, out, _ = run(
        capsys,
        "inverse",
        "--pose",
        "0.5",
        "-0.2",
        "1.3",
        "0.3",
        "-0.2",
        "0.8",
        "--normalized",
        "0.1",
        "-0.2",
        "-0.5",
        "--lambda-max",  # the default bound is m g/2 (Fig. 9(a)); robot 2 carries 1.46 N here
        "2.0",
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    assert set(d) >= {
        "robots",
        "attachments",
        "tensions",
        "normalized",
        "residual",
        "valid",
        "violations",
    }
    robots, att, lam = (np.array(d[k]) for k in ("robots", "attachments", "tensions"))
    res = equilibrium_residual(
        robots, att, np.array([0.5, -0.2, 1.3]), team.payload.mass, team.gravity, lam
    )
    assert res < 1e-9 and d["residual"] < 1e-9
    np.testing.assert_allclose(np.linalg.norm(robots - att, axis=1), 1.0, rtol=1e-12)
    assert np.array(d["normalized"]).shape == (3, 3)
    assert d["valid"] is True and d["violations"] == []


def test_inverse_reports_violations(capsys):
    code, out, _ = run(
        capsys,
        "inverse",
        "--pose",
        "0",
        "0",
        "1",
        "0",
        "0",
        "0",
        "--normalized",
        "0",
        "0",
        "-0.9",
        "--lambda-max",
        "1.0",
        "--min-separation",
        "1.6",
        "--json",
    )
    d = json.loads(out)
    assert code == 0 and d["valid"] is False
    assert any("exceeds lambda_max" in v for v in d["violations"])
    assert any("apart" in v for v in d["violations"])


@pytest.mark.parametrize("yaml_name", ["square.yaml", "hexagon.yaml"])
def test_inverse_allocate_general_n(capsys, yaml_name):
    code, out, _ = run(
        capsys,
        "inverse",
        "--pose",
        "0",
        "0",
        "2",
        "0.2",
        "0.1",
        "0",
        "--allocate",
        "--lambda-max",
        "2.5",
        "--payload",
        str(EXAMPLES / yaml_name),
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    assert d["residual"] < 1e-8 and max(d["tensions"]) <= 2.5 + 1e-9
    assert len(d["robots"]) == (4 if yaml_name == "square.yaml" else 6)


def test_workspace_json_and_files(capsys, tmp_path):
    npz, png = tmp_path / "m.npz", tmp_path / "m.png"
    code, out, _ = run(
        capsys,
        "workspace",
        "--pose",
        "0",
        "0",
        "1",
        "0",
        "0",
        "0",
        "--grid",
        "41",
        "--out",
        str(npz),
        "--plot",
        str(png),
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    assert set(d) >= {"points", "valid_points", "valid_fraction", "seconds"}
    assert d["points"] == 41**3 and 0 < d["valid_fraction"] < 0.2
    with np.load(npz) as z:
        assert int(z["mask"].sum()) == d["valid_points"]
    assert png.stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz", "m.png"]


def test_workspace_methods_agree(capsys):
    outs = []
    for method in ("kernel", "numpy"):
        code, out, _ = run(
            capsys,
            "workspace",
            "--grid",
            "31",
            "--pose",
            "0",
            "0",
            "1",
            "0.1",
            "0.2",
            "0",
            "--method",
            method,
            "--json",
        )
        assert code == 0
        outs.append(json.loads(out)["valid_points"])
    assert outs[0] == outs[1] > 0


BAD = [
    (
        ["inverse", "--pose", "0", "0", "1", "1.7", "0", "0", "--normalized", "0", "0", "0"],
        "pose.roll",
    ),
    (["inverse", "--pose", "0", "0", "1", "nan", "0", "0", "--normalized", "0", "0", "0"], "NaN"),
    (["inverse", "--pose", "0", "0", "1", "0", "0", "--normalized", "0", "0", "0"], "error:"),
    (["inverse", "--pose", "0", "0", "1", "0", "0", "0"], "exactly one of"),
    (
        [
            "inverse",
            "--pose",
            "0",
            "0",
            "1",
            "0",
            "0",
            "0",
            "--normalized",
            "0",
            "0",
            "0",
            "--payload",
            "/no/such.yaml",
        ],
        "cannot read",
    ),
    (
        [
            "inverse",
            "--pose",
            "0",
            "0",
            "1",
            "0",
            "0",
            "0",
            "--normalized",
            "0",
            "0",
            "0",
            "--payload",
            str(EXAMPLES / "square.yaml"),
        ],
        "exactly 3",
    ),
    (
        ["inverse", "--pose", "0", "0", "1", "0", "0", "0", "--allocate", "--lambda-max", "0.5"],
        "lambda_max",
    ),
    (["workspace", "--grid", "1"], "grid"),
    (["workspace", "--range", "1", "-1"], "range"),
    (["workspace", "--lambda-max-frac", "-0.5"], "lambda-max-frac"),
    (["nonsense"], "error:"),
]


@pytest.mark.parametrize(("args", "needle"), BAD)
def test_bad_input_one_line(capsys, args, needle):
    code, out, err = run(capsys, *args)
    assert code != 0
    assert out == ""  # nothing half-written on stdout
    assert needle in err
    assert err.count("\n") == 1 and err.startswith("error:")
    assert "Traceback" not in err


def test_bad_yaml_files(capsys, tmp_path):
    for text, needle in [
        ("payload: {mass: 1, attachments: [[0,0,0],[1,0,0],[2,0,0]]}", "collinear"),
        ("payload: {mass: 1, attachments: [[0,0,0],[1,0,0],[0,1,0]], com: [3,3,0]}", "payload.com"),
        (
            "payload: {mass: 1, attachments: [[0,0,0],[1,0,0],[0,1,0]]}\ncables: {length: -1}",
            "cables.length",
        ),
        ("payload: {mass: 1, attachments: [[0,0,0],[1,0,0]", "malformed YAML"),
    ]:
        f = tmp_path / "t.yaml"
        f.write_text(text)
        code, _, err = run(
            capsys,
            "inverse",
            "--pose",
            "0",
            "0",
            "1",
            "0",
            "0",
            "0",
            "--normalized",
            "0",
            "0",
            "0",
            "--payload",
            str(f),
        )
        assert code == 2 and needle in err and err.count("\n") == 1


def test_console_script_entry_point(tmp_path):
    """The installed interpreter path: a real subprocess, as a user runs it."""
    ok = subprocess.run(
        [
            sys.executable,
            "-m",
            "aerotow.cli.main",
            "inverse",
            "--pose",
            "0",
            "0",
            "1",
            "0",
            "0",
            "0",
            "--normalized",
            "0",
            "0",
            "-0.9",
            "--json",
        ],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["valid"] is True
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "aerotow.cli.main",
            "inverse",
            "--pose",
            "0",
            "0",
            "1",
            "0",
            "2",
            "0",
            "--normalized",
            "0",
            "0",
            "-0.9",
        ],
        capture_output=True,
        text=True,
    )
    assert (
        bad.returncode == 2
        and bad.stderr.startswith("error: pose.pitch")
        and "Traceback" not in bad.stderr
    )


def test_demo_writes_everything(capsys, tmp_path):
    code, out, err = run(capsys, "demo", "--out", str(tmp_path), "--grid", "41")
    assert code == 0
    # not a terminal here: a status line per stage on stderr says what the demo is doing
    assert "aerotow demo [" in err and "simulating pose-sequence" in err
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "fig3.png",
        "fig4b.png",
        "fig9a.png",
        "pose-sequence",
        "report.html",
        "summary.json",
        "table1.md",
        "workspace_fig9a.npz",
    ]
    assert sorted(p.name for p in (tmp_path / "pose-sequence").iterdir()) == [
        "log.parquet",
        "run.png",
        "scenario.yaml",
        "summary.json",
    ]
    report = (tmp_path / "report.html").read_text()
    # one replay, loaded by the page on demand (a folder report inlines the viewer once)
    assert report.count("class='replay-slot'") == 1 and "fig9a.png" in report
    # the count it says is the count of files it wrote
    written = [p for p in tmp_path.rglob("*") if p.is_file() and not p.name.startswith(".")]
    assert f"wrote {len(written)} files in" in err, err[-400:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert all(c["valid"] for c in summary["configs"].values())
    direct = summary["direct"]["configs"]
    assert direct["Fig. 9(b)"]["design_unique"] and direct["Fig. 4 (ours)"]["design_unique"]
    assert not direct["Fig. 9(c)"]["design_unique"]  # a flipped stable rest exists there
    assert direct["Fig. 4 (ours)"]["all_taut_rests"] >= 5
    exp = summary["experiments"]
    assert set(exp) == {
        "lift-failure",
        "disturbance-fig9b",
        "disturbance-max-frequency",
        "pose-sequence",
    }
    assert exp["pose-sequence"]["configuration_only"]["worst_hold_position_error_m"] < 0.05
    assert "Fig. 9(b)" in out


def test_help_everywhere(capsys):
    for args in ([], ["inverse"], ["workspace"], ["demo"]):
        code, out, _ = run(capsys, *args, "--help")
        assert code == 0 and "Usage" in out


def test_direct_json(capsys, team, tmp_path):
    from aerotow.statics import solve_normalized

    q = solve_normalized(team, np.array([0, 0, 1.5]), np.eye(3), -0.04, -0.31, -0.48).robots
    png, md = tmp_path / "f4.png", tmp_path / "t1.md"
    code, out, _ = run(
        capsys,
        "direct",
        "--robots",
        *map(str, q.ravel()),
        "--design",
        "0",
        "0",
        "1.5",
        "0",
        "0",
        "0",
        "--taut-only",
        "--plot",
        str(png),
        "--table",
        str(md),
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    eqs = d["equilibria"]
    assert len(eqs) >= 5 and d["stable_count"] == 1 and d["all_taut_count"] == len(eqs)
    for e in eqs:
        assert set(e) >= {
            "position",
            "rotation",
            "attachments",
            "tensions",
            "taut",
            "valid",
            "signature",
            "hessian_eigenvalues",
            "natural_frequencies_hz",
            "stable",
        }
        res = equilibrium_residual(
            q,
            np.array(e["attachments"]),
            np.array(e["position"]),
            team.payload.mass,
            team.gravity,
            np.array(e["tensions"]),
        )
        assert res < 1e-9
        assert sum(e["signature"]) == 3
    assert d["design"]["found"] and d["design"]["stable"] and d["design"]["unique"]
    assert png.stat().st_size > 10_000 and md.read_text().count("\n") == len(eqs) + 2


def test_direct_general_n_from_file(capsys, tmp_path):
    """Four robots: splayed cables (determinate tensions) and vertical, parallel cables (statically
    indeterminate, found through three-cable sets with the fourth at its length)."""
    from aerotow.model import Pose, load_team

    sq = load_team(EXAMPLES / "square.yaml")
    pose = Pose.from_euler([0, 0, 1.5], 0.0, 0.0, 0.0)
    att = pose.to_world(sq.payload.attachments, sq.payload.com)
    radial = att - pose.position
    splay = radial * 0.35 + [0, 0, 1.0]
    splayed = att + splay / np.linalg.norm(splay, axis=1, keepdims=True) * sq.cable_lengths[:, None]
    parallel = att + sq.cable_lengths[:, None] * np.array([0.0, 0.0, 1.0])
    for robots, extra in ((splayed, ["--taut-only"]), (parallel, [])):
        f = tmp_path / "robots.txt"
        f.write_text("\n".join(" ".join(f"{v:.12f}" for v in row) for row in robots) + "\n")
        code, out, _ = run(
            capsys,
            "direct",
            "--robots-file",
            str(f),
            "--payload",
            str(EXAMPLES / "square.yaml"),
            "--samples",
            "32",
            "--json",
            *extra,
        )
        assert code == 0
        d = json.loads(out)
        hit = [
            e for e in d["equilibria"] if np.abs(np.array(e["position"]) - [0, 0, 1.5]).max() < 1e-6
        ]
        assert len(hit) == 1 and hit[0]["valid"] and all(hit[0]["taut"])
        assert hit[0]["stable"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["direct", "--robots", "0", "0", "1", "1", "0", "1", "0", "1", "nan"], "NaN"),
        (["direct", "--robots", "0", "0", "1", "9", "0", "1", "0", "1", "1"], "further apart"),
        (
            ["direct", "--robots", "0", "0", "1", "1", "0", "1", "0", "1", "1", "--samples", "2"],
            "samples",
        ),
        (["direct"], "exactly one of"),
    ],
)
def test_direct_bad_input(capsys, args, needle):
    code, out, err = run(capsys, *args)
    assert code == 2 and out == "" and needle in err and err.count("\n") == 1


def test_simulate_and_scenarios(capsys, tmp_path):
    code, out, _ = run(capsys, "scenarios", "list")
    assert code == 0 and "hover" in out and "free-oscillation" in out
    code, out, _ = run(capsys, "scenarios", "show", "hover")
    assert code == 0 and out.startswith("name: hover")
    code, out, _ = run(capsys, "scenarios", "show", "hover", "--full")
    assert code == 0 and "payload_aware:" in out and "latency_s: 0.0" in out
    code, out, _ = run(
        capsys, "simulate", "hover", "--out", str(tmp_path / "h"), "--duration", "1", "--json"
    )
    assert code == 0
    d = json.loads(out)
    assert d["sim_time_s"] == pytest.approx(1.0) and d["log_rows"] == 101
    import pyarrow.parquet as pq

    log = pq.read_table(tmp_path / "h" / "log.parquet").to_pandas()
    assert len(log) == 101 and {"t", "payload_qw", "robot2_nu4", "tension0", "taut2"} <= set(
        log.columns
    )
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nrates: {command_hz: 0}\n")
    code, out, err = run(capsys, "simulate", str(bad), "--out", str(tmp_path / "b"))
    assert code == 2 and "rates.command_hz" in err and err.count("\n") == 1 and out == ""
    code, _, err = run(capsys, "simulate", "nosuch", "--out", str(tmp_path / "c"))
    assert code == 2 and "not a built-in scenario" in err
    code, _, err = run(capsys, "scenarios", "show", "nosuch")
    assert code == 2 and "not a built-in scenario" in err
