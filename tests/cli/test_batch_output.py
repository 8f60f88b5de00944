"""Output for batch use: plain progress lines off a terminal, and the sweep's per-point table."""

import json
import re
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from drivengas import io
from drivengas.analysis.statistics import MIN_INTERVALS_FOR_ERRORS
from drivengas.cli import app
from drivengas.cli.common import (
    PROGRESS_EVERY_FRACTION,
    PROGRESS_EVERY_SECONDS,
    ProgressLines,
    pm_text,
    simulation_progress,
    sweep_progress,
)

runner = CliRunner()
LINE = re.compile(
    r"^(?P<name>drivengas \w+): (?P<pct>\d+)% done(?: \((?P<detail>[^)]*)\))?, "
    r"(?P<rate>[0-9.e+]+|\?) collisions/s, (?P<left>[0-9:]+|\?) left, [0-9:]+ elapsed$"
)


class FakeClock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def reporter(clock, **kw):
    lines = []
    return ProgressLines("drivengas test", write=lines.append, clock=clock, **kw), lines


def percents(lines):
    return [int(m["pct"]) for m in map(LINE.match, lines) if m]


# --------------------------------------------------------------------------- the rule


def test_fast_work_prints_every_tenth():
    clock = FakeClock()
    p, lines = reporter(clock)
    p.start("what runs")
    for i in range(1, 201):  # 0.5 % per second: the 10 % rule comes first
        clock.now += 1.0
        p.update(i / 200, 1e6, (200 - i) * 1.0, "phase")
    p.finish()  # the 100 % line was the end line: nothing more
    assert lines[0] == "drivengas test: what runs"
    assert all(LINE.match(line) for line in lines[1:]), lines
    # the first update, then each 10 % more, the last one at 100 %
    assert percents(lines) == [0, *range(10, 101, 10)]
    assert "(phase)" in lines[1] and "0:00 left" in lines[-1]
    assert "1e+06 collisions/s" in lines[1] and "3:19 left" in lines[1]
    p.update(1.0, 1e6, 0.0)  # after the end: silent
    assert len(lines) == 12


def test_slow_work_prints_every_five_minutes():
    clock = FakeClock()
    p, lines = reporter(clock)
    times = []
    for i in range(1, 41):  # 0.1 % per minute: the 5-minute rule comes first
        clock.now += 60.0
        p.update(i / 1000, 1e6, 1e5)
        if len(lines) > len(times):
            times.append(clock.now)
    assert np.allclose(np.diff(times), PROGRESS_EVERY_SECONDS)
    assert len(lines) == 1 + (40 - 1) * 60 // int(PROGRESS_EVERY_SECONDS)
    assert "27:46:40 left" in lines[0]


def test_whichever_comes_first_from_the_last_line():
    clock = FakeClock()
    p, lines = reporter(clock)
    p.update(0.0, 1.0, 10.0)
    clock.now += 299.0
    p.update(0.05, 1.0, 10.0)  # neither 5 min nor 10 %
    assert len(lines) == 1
    clock.now += 1.0
    p.update(0.06, 1.0, 10.0)  # 5 min: a line, and the 10 % count starts from it
    clock.now += 1.0
    p.update(0.15, 1.0, 10.0)
    assert percents(lines) == [0, 6]
    p.update(0.16, 1.0, 10.0)
    assert percents(lines) == [0, 6, 16]
    # a line is due at exactly 10 % more, even where binary fractions fall short
    q, more = reporter(FakeClock())
    for f in (0.1, 0.2, 0.3):
        q.update(f, 1.0, 1.0)
    assert percents(more) == [10, 20, 30]
    assert PROGRESS_EVERY_FRACTION == 0.1 and PROGRESS_EVERY_SECONDS == 300.0


def test_end_lines():
    clock = FakeClock()
    p, lines = reporter(clock)
    p.finish()  # no update at all: nothing was left to run
    assert lines == ["drivengas test: finished, 0:00 elapsed"]

    p, lines = reporter(clock)
    p.update(0.95, 2e6, 5.0, "19/20 tasks, 1 failed")
    clock.now += 65.0
    p.finish()
    assert lines[-1] == (
        "drivengas test: ended at 95% done (19/20 tasks, 1 failed), 2e+06 collisions/s, "
        "1:05 elapsed"
    )

    p, lines = reporter(clock)
    with pytest.raises(KeyboardInterrupt), p.running():
        p.update(0.4321, 0.0, float("inf"), "measuring")
        raise KeyboardInterrupt
    assert LINE.match(lines[0])["rate"] == "?" and LINE.match(lines[0])["left"] == "?"
    assert lines[-1] == "drivengas test: stopped at 43% done (measuring), 0:00 elapsed"

    p, lines = reporter(clock)
    with pytest.raises(ValueError), p.running():
        raise ValueError  # before any update: the error says it all
    assert lines == []


# --------------------------------------------------------------------------- the adapters


def test_simulation_progress_off_a_terminal(capsys):
    total, per_step_seconds = 50, 0.2
    with simulation_progress("N = 5, a run") as report:
        for step in range(1, total + 1):
            report(
                SimpleNamespace(
                    phase="equilibrating" if step <= 10 else "measuring",
                    step=step,
                    total_steps=total,
                    time=0.1 * step,
                    collisions_per_particle=float(step),
                    collisions_per_second=1234.0,
                    wall_seconds=per_step_seconds * step,
                )
            )
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "drivengas simulate: N = 5, a run"
    assert percents(lines) == [2, 12, 22, 32, 42, 52, 62, 72, 82, 92, 100]
    # time left: the run's own time per step so far, times the steps left
    first = LINE.match(lines[1])
    assert first["detail"] == "equilibrating" and first["rate"] == "1.23e+03"
    assert first["left"] == "0:10"  # 49 steps x 0.2 s
    assert LINE.match(lines[-1])["detail"] == "measuring"


def test_sweep_progress_off_a_terminal(capsys):
    def task(done, rate, left, failed=0):
        return SimpleNamespace(
            tasks_done=done, tasks_total=4, collisions_per_second=rate, seconds_left=left,
            failed=failed,
        )  # fmt: skip

    with sweep_progress("drivengas reproduce") as report:
        report(task(0, 0.0, float("inf")))
        for done in range(1, 4):
            report(task(done, 5e5, 30.0 * (4 - done), failed=int(done == 3)))
    lines = capsys.readouterr().err.splitlines()
    assert [LINE.match(line)["name"] for line in lines[:-1]] == ["drivengas reproduce"] * 4
    assert percents(lines) == [0, 25, 50, 75]
    assert LINE.match(lines[3])["detail"] == "3/4 tasks, 1 failed"
    assert lines[-1].startswith("drivengas reproduce: ended at 75% done (3/4 tasks, 1 failed)")


# --------------------------------------------------------------------------- the commands

SMALL = [
    "system.n_particles=200",
    "system.box=36.0",
    'intruders=[{shape="disk", x=12.0, y=18.0, radius=3.0},'
    ' {shape="disk", x=24.0, y=18.0, radius=3.0}]',
    "run.equilibration=20",
    "run.collisions_per_particle=100",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=0",
]


def test_simulate_prints_plain_lines_to_a_log(tmp_path):
    args = ["simulate", "--out", str(tmp_path / "o"), "--json"]
    for item in SMALL:
        args += ["--set", item]
    result = runner.invoke(app, args)  # CliRunner's stderr is not a terminal
    assert result.exit_code == 0, result.output
    json.loads(result.stdout)  # the progress stays off stdout
    lines = result.stderr.splitlines()
    assert lines[0].startswith("drivengas simulate: N = 200, 20 + 100 collisions per particle")
    ours = [line for line in lines[1:] if "% done" in line]
    progress = [LINE.match(line) for line in ours]
    assert progress and all(progress), lines
    steps = (20 + 100) // 2
    pct = percents(lines)
    assert pct[0] < 10 and pct[-1] == 100
    # one line per 10 % (to a step), the last at the end
    for a, b in zip(pct[:-2], pct[1:-1], strict=True):
        assert 9 <= b - a <= 10 + 100 // steps + 1
    assert len(pct) == 2 + int((1.0 - 1 / steps) / 0.1 - 1e-9)
    assert progress[0]["detail"] == "equilibrating" and progress[-1]["detail"] == "measuring"
    assert progress[-1]["left"] == "0:00" and float(progress[-1]["rate"]) > 0


SWEEP_TOML = """
replicas = 2
chunk_collisions_per_particle = 60

[base.system]
n_particles = 200
box = 36.0
[base.run]
equilibration = 20
collisions_per_particle = 80
sample_every = 2
structure_every = 0
[[base.intruders]]
shape = "disk"
x = 12.0
y = 18.0
radius = 3.0
[[base.intruders]]
shape = "disk"
x = 24.0
y = 18.0
radius = 3.0

[grid]
"run.interval" = [4, 20]
"""


@pytest.fixture(scope="module")
def sweep_run(tmp_path_factory):
    pytest.importorskip("distributed")
    root = tmp_path_factory.mktemp("sweep")
    path = root / "sweep.toml"
    path.write_text(SWEEP_TOML)
    out = root / "out"
    args = ["sweep", str(path), "--out", str(out)]
    first = runner.invoke(app, [*args, "--workers", "1"], env={"COLUMNS": "300"})
    again = runner.invoke(app, [*args, "--json"])  # all done: no cluster
    return path, out, first, again


def test_sweep_prints_plain_lines_to_a_log(sweep_run):
    _, out, first, _ = sweep_run
    assert first.exit_code == 0, first.output
    lines = first.stderr.splitlines()
    assert lines[0] == f"drivengas sweep: 2 state points x 2 replicas (4 runs) -> {out}"
    progress = [m for m in map(LINE.match, lines) if m]
    # 4 replicas x 2 chunks: each task is 12.5 %, so each gets a line
    assert [m["detail"] for m in progress] == [f"{i}/8 tasks" for i in range(9)]
    assert percents(lines) == [int(100 * i / 8) for i in range(9)]


def test_sweep_table_shows_the_physics_per_state_point(sweep_run):
    from drivengas.sweep import load_sweep, replica_dir

    path, out, first, again = sweep_run
    assert again.exit_code == 0, again.output
    points = json.loads(again.stdout)["state_points"]
    sweep = load_sweep(path)
    assert len(points) == 2
    for point, entry in zip(sweep.points, points, strict=True):
        assert entry["point"] == {"run.interval": f"{point.config.interval:g}"}
        # independent of merge_sweep: the replicas' own result files
        attrs = [dict(io.read_dataset(replica_dir(out, point, r) / "result.nc").attrs)
                 for r in range(2)]  # fmt: skip
        assert entry["replicas"] == 2
        assert entry["intervals"] == 2 * round(80 / point.config.interval)
        assert entry["intervals"] == sum(a["intervals"] for a in attrs)
        for name in ("temperature", "z", "force_antisymmetric"):
            values = np.array([a[name] for a in attrs])
            errors = np.array([a[f"{name}_err"] for a in attrs])
            assert entry[name] == pytest.approx(values.mean(), rel=1e-12)
            # the larger of the scatter / sqrt(R) and the propagated errors
            larger = max(values.std(ddof=1) / np.sqrt(2), np.sqrt((errors**2).sum()) / 2)
            assert entry[f"{name}_err"] == pytest.approx(larger)
            assert entry[f"{name}_err"] > 0
            # the table prints the same numbers
            assert pm_text(entry, name) in first.stdout
    # one table row per point; a starred error, explained under the table, below 20 intervals
    out_lines = first.stdout.splitlines()
    rows, notes = {}, {}
    for entry in points:
        where = f"run.interval = {entry['point']['run.interval']} "
        rows[entry["intervals"]] = [l for l in out_lines if where in l + " " and " +- " in l]
        notes[entry["intervals"]] = [l for l in out_lines if l.startswith(f"* {where.strip()}:")]
    few, many = sorted(rows)
    assert few < MIN_INTERVALS_FOR_ERRORS <= many
    assert len(rows[few]) == len(rows[many]) == 1
    assert rows[few][0].count(" +- ") == 3 and rows[few][0].count(" *") == 3
    assert notes[few] == [f"* run.interval = 20: only {few} intervals: error unreliable below 20"]
    assert "*" not in rows[many][0] and notes[many] == []
    header = next(l for l in out_lines if "state point" in l and "T_s" in l)
    for heading in ("T_s/T_MF", " Z ", "(F_B - F_A)/2", "intervals"):
        assert heading in header


def test_sweep_table_in_a_pipe_is_as_wide_as_the_others(capsys, monkeypatch):
    """Piped, the per-point table gets the 120 columns of every table, not rich's 80."""
    from drivengas.cli.common import PIPED_TABLE_WIDTH
    from drivengas.cli.sweep import _print_points

    monkeypatch.delenv("COLUMNS", raising=False)
    point = {
        "point": {"intruders": "2 disks, D_AB = 30", "system.alpha": "0.8"},
        "replicas": 2,
        "intervals": 40,
    }
    for name, value, error in (
        ("temperature", 0.9172, 0.0011),
        ("z", 1.9251, 0.0009),
        ("force_antisymmetric", -0.0061, 0.0341),
    ):
        point[name], point[f"{name}_err"] = value, error
    _print_points([point])
    lines = capsys.readouterr().out.splitlines()
    assert max(map(len, lines)) <= PIPED_TABLE_WIDTH
    assert any("(F_B - F_A)/2" in line for line in lines)
    assert any(pm_text(point, "force_antisymmetric") in line for line in lines)
