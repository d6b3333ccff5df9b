"""The ``sweep`` command (issue 13): parameter studies of in-process missions on Dask distributed.

Points are kept short (1 cycle, ``max_sim_time`` of a few sim seconds) so the file stays quick; the
clusters are real: a LocalCluster started by the command, or a ``dask scheduler`` and ``dask
worker`` processes on 127.0.0.1.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

STUDY_4 = """\
cycles: 1
max_sim_time: {sim}
grid:
  gait.anchoring_force: [240, 260]
  soil.friction_coefficient: [0.4, 0.5]
plots: [advancement_mm, peak_pad_force_fam_right_n]
"""

# Generous: the machine is shared; a point takes ~1-5 s wall, a cluster a few seconds to start.
SWEEP_TIMEOUT = 240.0


def _study(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _log(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "sweep.log").read_text().splitlines() if line.strip()]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _sweep(spawn, *args: str, name: str = "sweep"):
    proc = spawn(sys.executable, "-m", "bore_tools.sweep", *args, "--no-progress", name=name)
    return proc


def _cluster(spawn, workers: int = 2, nanny: bool = True) -> tuple[str, object]:
    """A ``dask scheduler`` and ``workers`` ``dask worker`` processes on loopback."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    spawn("dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard", name="scheduler")
    for i in range(workers):
        spawn(
            "dask", "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--nworkers", "1",
            "--no-dashboard", "--name", f"w{i}", "--nanny" if nanny else "--no-nanny", name=f"worker{i}",
        )  # fmt: skip
    client = Client(address, timeout=60)
    client.wait_for_workers(workers, timeout=120)
    return address, client


def _shutdown(client: object) -> None:
    """Stop scheduler and workers through the scheduler: quicker than signals (a worker that
    gets SIGINT with its nanny waits 8 s before the nanny kills it); spawn's teardown reaps the rest."""
    try:
        client.shutdown()
    finally:
        client.close()


def _check_complete(out: Path, n: int) -> list[dict[str, str]]:
    rows = _rows(out)
    assert len(rows) == n
    keys = [r["key"] for r in rows]
    assert len(set(keys)) == n, "a row written twice"
    for r in rows:
        assert r["status"] == "ok", r
        folder = out / r["run_dir"]
        assert (folder / "summary.json").exists()
        assert (folder / "config" / "robot.yaml").exists() and (folder / "config" / "gains.yaml").exists()
        assert float(r["sim_time_s"]) > 0 and float(r["wall_time_s"]) > 0
        assert r["reached_done"] == "False"
        assert r["stopped_reason"].startswith("max_sim_time")
    recorded = [e["key"] for e in _log(out)]
    assert sorted(recorded) == sorted(keys), "each point recorded exactly once"
    return rows


@pytest.mark.e2e
def test_local_cluster_four_points_then_rerun_runs_none(tmp_path: Path, spawn) -> None:
    out = tmp_path / "out"
    study = _study(tmp_path, STUDY_4.format(sim=2.0))
    proc = spawn(
        "ros2", "run", "bore_tools", "sweep", str(study), "--out", str(out), "--workers", "2", name="sweep"
    )
    assert proc.wait(timeout=SWEEP_TIMEOUT) == 0, proc.output()
    assert "local cluster, 2 worker processes on 127.0.0.1" in proc.output()
    rows = _check_complete(out, 4)
    assert {(r["gait.anchoring_force"], r["soil.friction_coefficient"]) for r in rows} == {
        ("240", "0.4"), ("240", "0.5"), ("260", "0.4"), ("260", "0.5"),
    }  # fmt: skip
    # The swept values reach the mission: the pads press with the anchoring force swept.
    for r in rows:
        assert abs(float(r["peak_pad_force_fam_right_n"]) - float(r["gait.anchoring_force"])) < 10.0
    gains = (out / rows[0]["run_dir"] / "config" / "gains.yaml").read_text()
    assert "anchoring_force: 240" in gains and "cycles: 1" in gains
    for fig in ("advancement_mm", "peak_pad_force_fam_right_n"):
        for key in ("gait.anchoring_force", "soil.friction_coefficient"):
            assert (out / f"{fig}_vs_{key}.png").stat().st_size > 0
    stamps = {r["key"]: (out / r["run_dir"] / "summary.json").stat().st_mtime_ns for r in rows}
    # results.parquet (pyarrow is a dependency) holds the CSV's rows, the numbers as numbers.
    import pyarrow.parquet as pq

    table = pq.read_table(out / "results.parquet").to_pylist()
    assert [t["key"] for t in table] == [r["key"] for r in rows]
    for t, r in zip(table, rows, strict=True):
        assert t["advancement_mm"] == pytest.approx(float(r["advancement_mm"]))
        assert t["gait.anchoring_force"] == float(r["gait.anchoring_force"])
    assert "dashboard http://127.0.0.1:" in proc.output()

    again = _sweep(spawn, str(study), "--out", str(out), name="rerun")
    assert again.wait(timeout=SWEEP_TIMEOUT) == 0, again.output()
    assert "4 points, 4 finished already, 0 to run" in again.output()
    assert "sweep: local cluster" not in again.output()  # nothing to run: no cluster is started
    assert _rows(out) == rows
    assert {k: (out / "points" / k / "summary.json").stat().st_mtime_ns for k in stamps} == stamps
    assert len(_log(out)) == 4


@pytest.mark.e2e
def test_external_scheduler_and_workers(tmp_path: Path, spawn) -> None:
    address, client = _cluster(spawn, workers=2, nanny=False)
    try:
        pids = set(client.run(os.getpid).values())
        out = tmp_path / "out"
        study = _study(tmp_path, STUDY_4.format(sim=2.0))
        proc = _sweep(spawn, str(study), "--out", str(out), "--scheduler", address)
        assert proc.wait(timeout=SWEEP_TIMEOUT) == 0, proc.output()
        assert f"cluster {address}" in proc.output()
        assert "dashboard http" not in proc.output()  # started with --no-dashboard: no dead link printed
        rows = _check_complete(out, 4)
        # Every point ran in one of the separately started worker processes.
        assert {int(r["worker"].rsplit(":", 1)[1]) for r in rows} <= pids
    finally:
        _shutdown(client)


@pytest.mark.e2e
def test_point_that_raises_is_recorded_and_the_others_finish(tmp_path: Path, spawn) -> None:
    # control_rate 300 Hz passes the gains file's range [1, 10000] but the world refuses it at build
    # time: 1000 Hz physics is not an integer number of substeps of it.
    out = tmp_path / "out"
    study = _study(tmp_path, "cycles: 1\nmax_sim_time: 1.0\ngrid:\n  control_rate: [100, 300, 200]\n")
    proc = _sweep(spawn, str(study), "--out", str(out), "--workers", "1")
    assert proc.wait(timeout=SWEEP_TIMEOUT) == 0, proc.output()
    rows = {r["control_rate"]: r for r in _rows(out)}
    assert set(rows) == {"100", "300", "200"}
    assert rows["100"]["status"] == rows["200"]["status"] == "ok"
    bad = rows["300"]
    assert bad["status"] == "error" and "integer number of substeps" in bad["error"], bad
    assert json.loads((out / bad["run_dir"] / "error.json").read_text())["traceback"]
    assert not (out / bad["run_dir"] / "summary.json").exists()
    assert "1 with an error" in proc.output()
    # A rerun keeps the recorded error (a finished point) unless asked to retry it.
    again = _sweep(spawn, str(study), "--out", str(out), name="rerun")
    assert again.wait(timeout=SWEEP_TIMEOUT) == 0 and "0 to run" in again.output(), again.output()


@pytest.mark.e2e
def test_ctrl_c_keeps_finished_points_and_a_rerun_completes(tmp_path: Path, spawn) -> None:
    out = tmp_path / "out"
    study = _study(tmp_path, STUDY_4.format(sim=3.0))
    proc = _sweep(spawn, str(study), "--out", str(out), "--workers", "1")
    deadline = time.monotonic() + SWEEP_TIMEOUT
    while not ((out / "sweep.log").exists() and _log(out)) and time.monotonic() < deadline:
        assert proc.proc.poll() is None, proc.output()
        time.sleep(0.05)
    proc.signal(signal.SIGINT)  # the terminal's Ctrl-C: the whole process group
    assert proc.wait(timeout=60) == 130, proc.output()
    assert "interrupted, finished points kept" in proc.output()
    kept = _rows(out)
    assert 1 <= len(kept) < 4 and all(r["status"] == "ok" for r in kept)
    assert sorted(r["key"] for r in kept) == sorted(e["key"] for e in _log(out))
    again = _sweep(spawn, str(study), "--out", str(out), "--workers", "2", name="rerun")
    assert again.wait(timeout=SWEEP_TIMEOUT) == 0, again.output()
    assert f"{len(kept)} finished already, {4 - len(kept)} to run" in again.output()
    _check_complete(out, 4)


@pytest.mark.mission
def test_point_timeout_is_recorded(capfd: pytest.CaptureFixture[str]) -> None:
    """The worker function stops a point that runs past its wall-time limit and says so; the
    mission loop stops itself between ticks, so nothing lands in a library's code (a GC callback)."""
    import dataclasses

    from bore_control.config import load_gains, load_robot_params
    from bore_sim.plant import load_plant_params
    from bore_tools.sweep.runner import run_point

    spec = {
        "key": "t", "mode": "inprocess", "max_sim_time": 500.0, "timeout": 0.5,
        "robot": dataclasses.asdict(load_robot_params()), "gains": dataclasses.asdict(load_gains()),
        "plant": dataclasses.asdict(load_plant_params()),
    }  # fmt: skip
    result = run_point(spec)
    # The mission (to DONE, ~100 s of sim) would end "ok": an error "timeout" is the limit acting.
    assert result["status"] == "error" and result["error"].startswith("timeout"), result
    assert "wall-time deadline reached at tick" in result["error"], result
    err = capfd.readouterr().err
    assert "Exception ignored" not in err and "Traceback" not in err, err


DASHBOARD_PROBE = """
import urllib.request
from distributed import Client
from bore_tools.sweep.cluster import _dashboard_link, _local_cluster
with _local_cluster(1) as cluster, Client(cluster) as client:
    link = _dashboard_link(client, local=True)
    print("link", link, flush=True)
    with urllib.request.urlopen(link, timeout=60) as page:
        body = page.read().decode(errors="replace").lower()
    print("status", page.status, "bokeh page" if "bokeh" in body and "needs bokeh" not in body else "no page")
"""


@pytest.mark.mission
def test_dashboard_is_served(spawn) -> None:
    """bokeh is a dependency: the local cluster's dashboard link serves its status page (in a
    process of its own: the cluster's worker processes and resource tracker end with it)."""
    probe = spawn(sys.executable, "-c", DASHBOARD_PROBE, name="dashboard")
    assert probe.wait(timeout=SWEEP_TIMEOUT) == 0, probe.output()
    assert "link http://127.0.0.1:" in probe.output()
    assert "status 200 bokeh page" in probe.output(), probe.output()


@pytest.mark.e2e
def test_lost_scheduler_fails_the_sweep_and_leaves_running_points_unfinished(tmp_path: Path, spawn) -> None:
    """A ``dask scheduler`` process killed while a point runs: the sweep exits 3 with a one-line
    reason, records no error for the points in flight, and a plain rerun runs them."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = spawn(
        "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard", name="scheduler"
    )
    spawn(
        "dask", "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
        "--no-dashboard", name="worker",
    )  # fmt: skip
    out = tmp_path / "out"
    # Points long enough (15 s of sim time each, several wall seconds) to be caught running.
    study = _study(tmp_path, "cycles: 1\nmax_sim_time: 15\ngrid:\n  gait.anchoring_force: [240, 260]\n")
    with Client(address, timeout=60) as client:
        client.wait_for_workers(1, timeout=120)
        proc = _sweep(spawn, str(study), "--out", str(out), "--scheduler", address)
        running, deadline = None, time.monotonic() + SWEEP_TIMEOUT
        while running is None and time.monotonic() < deadline and proc.proc.poll() is None:
            keys = [str(k) for tasks in client.call_stack().values() for k in tasks]
            running = next((k.split("-")[2] for k in keys if k.startswith("bore-point-")), None)
            if running is None:
                time.sleep(0.05)
        assert running is not None, "no point was seen running: " + proc.output()
        scheduler.signal(signal.SIGKILL)
        code = proc.wait(timeout=SWEEP_TIMEOUT)
    output = proc.output()
    assert code == 3, output
    reason = [line for line in output.splitlines() if line.startswith("sweep: stopped, the engine failed")]
    assert len(reason) == 1 and "lost the Dask scheduler" in reason[0], output
    assert "left unfinished (a rerun of the same command runs them)" in reason[0]
    points = out / "points"
    assert not list(points.glob("*/error.json")), "a lost engine is no point's error"
    assert not (points / running / "summary.json").exists()
    finished = len(list(points.glob("*/summary.json")))
    assert finished < 2
    again = _sweep(spawn, str(study), "--out", str(out), "--workers", "1", name="rerun")
    assert again.wait(timeout=SWEEP_TIMEOUT) == 0, again.output()
    assert f"2 points, {finished} finished already, {2 - finished} to run" in again.output()
    assert (points / running / "summary.json").exists()


@pytest.mark.e2e
def test_worker_killed_mid_point_loses_and_duplicates_nothing(tmp_path: Path, spawn) -> None:
    address, client = _cluster(spawn, workers=2)
    try:
        out = tmp_path / "out"
        study = _study(tmp_path, STUDY_4.format(sim=4.0))
        proc = _sweep(spawn, str(study), "--out", str(out), "--scheduler", address)
        # Wait until a point is executing on a worker (not only assigned), then kill that process.
        victim, running, deadline = None, None, time.monotonic() + SWEEP_TIMEOUT
        while victim is None and time.monotonic() < deadline and proc.proc.poll() is None:
            for addr, tasks in client.call_stack().items():
                keys = [k for k in tasks if str(k).startswith("bore-point-")]
                if keys:
                    victim, running = addr, str(keys[0])
                    break
            else:
                time.sleep(0.05)
        assert victim is not None, "no point was seen running: " + proc.output()
        pid = client.run(os.getpid, workers=[victim])[victim]
        os.kill(pid, signal.SIGKILL)
        assert proc.wait(timeout=SWEEP_TIMEOUT) == 0, proc.output()
        rows = _check_complete(out, 4)
        key = running.split("-")[2]
        (row,) = [r for r in rows if r["key"] == key]
        assert int(row["worker"].rsplit(":", 1)[1]) != pid  # it ran again, elsewhere
        assert all(int(r["worker"].rsplit(":", 1)[1]) != pid for r in rows)
    finally:
        _shutdown(client)


BAD_STUDIES = {
    "unknown key": (
        "grid:\n  gait.anchoring_forc: [250]\n",
        "gait.anchoring_forc: unknown key (valid keys of gait",
    ),
    "unknown section": (
        "grid:\n  foo.bar: [1]\n",
        "foo.bar: unknown key (valid sections: robot.yaml: geometry",
    ),
    "out of range": (
        "grid:\n  soil.youngs_modulus_composite: [2e6, -1]\n",
        "soil.youngs_modulus_composite = -1: out of range, valid range (0, 1e+12]",
    ),
    "wrong type": (
        "grid:\n  gait.anchoring_force: [strong]\n",
        "gait.anchoring_force = 'strong': expected a number",
    ),
    "cross check": ("grid:\n  gait.release_force: [10, 400]\n", "gait.release_force = 400"),
    "cycles range": (
        "cycles: 0\ngrid:\n  gait.anchoring_force: [250]\n",
        "gait.cycles = 0: out of range, valid range [1, 1000]",
    ),
    "empty list": ("grid:\n  gait.anchoring_force: []\n", "gait.anchoring_force: empty list (empty design)"),
    "empty design": ("grid: {}\n", "grid: empty design"),
    "no design": ("cycles: 1\n", "no design: give grid:"),
    "both": (
        "grid: {gait.anchoring_force: [250]}\nrandom: {gait.anchoring_force: [200, 300]}\npoints: 2\n",
        "grid and random: give one of them, not both",
    ),
    "random range": (
        "random: {soil.friction_coefficient: [0.1, 5]}\npoints: 3\n",
        "soil.friction_coefficient = 5: out of range, valid range [0, 2]",
    ),
    "random order": ("random: {gait.anchoring_force: [300, 200]}\npoints: 3\n", "low must be below high"),
    "random points": ("random: {gait.anchoring_force: [200, 300]}\n", "points: missing"),
    "not a list": ("grid:\n  gait.anchoring_force: 250\n", "expected a list of values"),
    "a section": ("grid:\n  soil: [1]\n", "soil: a section, not a parameter"),
    "unknown study key": (
        "grid: {gait.anchoring_force: [250]}\nbogus: 1\n",
        "bogus: unknown key (valid keys: cycles",
    ),
    "unknown plot": ("grid: {gait.anchoring_force: [250]}\nplots: [nope]\n", "plots: nope: unknown figure"),
    "malformed": ("grid: [1, 2\n", "not valid YAML"),
    "empty file": ("", "got an empty file"),
}


@pytest.mark.parametrize("case", sorted(BAD_STUDIES))
def test_bad_study_refused(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from bore_tools.sweep.cli import main

    text, message = BAD_STUDIES[case]
    out = tmp_path / "out"
    assert main([str(_study(tmp_path, text)), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "sweep: refusing to start, bad input:" in err and message in err, err
    assert not out.exists()  # refused before anything ran


def test_bad_options_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from bore_tools.sweep.cli import main

    study = _study(tmp_path, "grid: {gait.anchoring_force: [250]}\n")
    assert main([str(study), "--out", str(tmp_path / "o"), "--bags"]) == 2
    assert "--bags: in-process points record no bag" in capsys.readouterr().err
    assert (
        main([str(study), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"])
        == 2
    )
    with pytest.raises(SystemExit) as exc:
        main([str(study), "--out", str(tmp_path / "o"), "--point-timeout", "-1"])
    assert exc.value.code == 2


def test_random_design_is_seeded_latin_hypercube(tmp_path: Path) -> None:
    from bore_tools.sweep.study import load_study

    text = (
        "random:\n  gait.anchoring_force: [210, 310]\n  plant.soil.friction_coefficient: [0.2, 0.6]\n"
        "points: 5\nseed: 3\n"
    )
    a = load_study(_study(tmp_path, text))
    b = load_study(_study(tmp_path, text, "again.yaml"))
    assert [p.values for p in a.points] == [p.values for p in b.points]
    assert len(a.points) == 5 and a.keys == ["gait.anchoring_force", "plant.soil.friction_coefficient"]
    # Latin hypercube: each of the 5 equal strata of each range holds exactly one point.
    for key, (lo, hi) in (
        ("gait.anchoring_force", (210, 310)),
        ("plant.soil.friction_coefficient", (0.2, 0.6)),
    ):
        strata = sorted(int((p.values[key] - lo) / (hi - lo) * 5) for p in a.points)
        assert strata == [0, 1, 2, 3, 4]
    assert a.points[0].gains["gait"]["anchoring_force"] == a.points[0].values["gait.anchoring_force"]
    assert (
        a.points[0].plant["soil"]["friction_coefficient"]
        == a.points[0].values["plant.soil.friction_coefficient"]
    )
    # The key is the effective configuration's: the same point from another study has the same key.
    assert len({p.key("inprocess", 2.0) for p in a.points}) == 5


@pytest.mark.e2e
def test_graph_mode_point_on_its_own_domain(tmp_path: Path, spawn) -> None:
    """--mode graph: the point runs as the ROS graph (bringup) on a domain of the pool, here this test
    session's own; the wall-time limit stops it early, the partial summary says why; --bags keeps the bag."""
    domain = os.environ["BORE_TEST_DOMAIN_ID"]
    out = tmp_path / "out"
    study = _study(tmp_path, "cycles: 1\ngrid:\n  gait.anchoring_force: [250]\n")
    proc = _sweep(
        spawn, str(study), "--out", str(out), "--mode", "graph", "--workers", "1", "--bags",
        "--point-timeout", "8", "--domain-ids", f"{domain}-{domain}",
    )  # fmt: skip
    assert proc.wait(timeout=SWEEP_TIMEOUT) == 0, proc.output()
    (row,) = _rows(out)
    assert row["status"] == "ok", row
    assert "exit code 4" in row["stopped_reason"] and "wall-time limit" in row["stopped_reason"], row
    summary = json.loads((out / row["run_dir"] / "summary.json").read_text())
    assert summary["run"]["mode"] == "graph" and summary["run"]["domain_id"] == int(domain)
    assert summary["run"]["mission"]["anchoring_force_n"] == 250.0
    assert (out / row["run_dir"] / "bag" / "metadata.yaml").exists()


@pytest.mark.e2e
def test_lost_cluster_of_workers_fails_the_sweep(tmp_path: Path, spawn) -> None:
    """The only ``dask worker`` killed while a point runs, the scheduler alive: after
    ``--no-worker-timeout`` without a worker the sweep stops with exit 3, no point error recorded."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    spawn("dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard", name="scheduler")
    worker = spawn(
        "dask", "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
        "--no-dashboard", name="worker",
    )  # fmt: skip
    out = tmp_path / "out"
    study = _study(tmp_path, "cycles: 1\nmax_sim_time: 15\ngrid:\n  gait.anchoring_force: [240, 260]\n")
    with Client(address, timeout=60) as client:
        client.wait_for_workers(1, timeout=120)
        proc = _sweep(
            spawn, str(study), "--out", str(out), "--scheduler", address, "--no-worker-timeout", "5"
        )
        deadline = time.monotonic() + SWEEP_TIMEOUT
        while time.monotonic() < deadline and proc.proc.poll() is None:
            keys = [str(k) for tasks in client.call_stack().values() for k in tasks]
            if any(k.startswith("bore-point-") for k in keys):
                break
            time.sleep(0.05)
        worker.signal(signal.SIGKILL)
        code = proc.wait(timeout=SWEEP_TIMEOUT)
        _shutdown(client)
    output = proc.output()
    assert code == 3, output
    assert "sweep: stopped, the engine failed: no Dask worker for 5 s" in output, output
    assert not list((out / "points").glob("*/error.json"))
