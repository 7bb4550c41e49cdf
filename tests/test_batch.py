"""Batches of cases: bad files isolated, resume after an interruption, local = Dask, scoring.

One small synthetic set (``invrecon synth``, 10 cases) with three files that are not good cases beside
it: a TOML file that is not a case file (skipped), one that is not valid TOML and a case without
``[solve]`` (error rows). Every batch uses the crash3 method: its compilation (about 10 s on 2 cores)
happens once in one spawned worker process and once in this process, which the in-process and Dask
runs then share.
"""

import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from invrecon.batch import engine, plan_chunks, read_results, run_batch, structure_key, worker
from invrecon.batch.cases import find_case_files
from invrecon.batch.engine import CRASH3_CHUNK_CASES, METHODS
from invrecon.batch.results import write_part
from invrecon.batch.score import score_results
from invrecon.batch.synthetic import APPROACH_ANGLE_RANGE, SPEED_RANGE, UNKNOWNS, synthetic_case
from invrecon.batch.worker import SINGLE_THREAD_ENVIRONMENT, limit_threads, solve_chunk
from invrecon.case import load_case, parse_case
from invrecon.cli import app
from invrecon.config import MULTI_OUTPUT_FUSION_VARIABLE, THREADS_VARIABLE, read_flags, solve_threads
from invrecon.inverse import build_problem, crash3, crash3_estimate, crash3_estimates

from .conftest import ACCORD, CASES

runner = CliRunner()

SYNTHETIC = 10
"""Synthetic cases of one structure: more than one chunk of a full solve (8 cases at most)."""

TEST_CHUNK = 4
"""The crash3 chunk of the interrupted batch: its 10 synthetic cases are then three chunks."""

TIMING = {"wall_time_s", "compile_time_s", "worker"}
"""Columns that differ between two runs of the same cases."""


@pytest.fixture(autouse=True, scope="module")
def _restore_thread_environment():
    # The batch command sets the single-thread variables for its worker processes; keep them out of
    # the rest of the test session. XLA_FLAGS keeps the flags this process started with (which
    # choose how forward-mode Jacobians are traced, invrecon.autodiff) and gets them back after.
    with pytest.MonkeyPatch.context() as patch:
        for name in SINGLE_THREAD_ENVIRONMENT:
            if name == "XLA_FLAGS":
                patch.setenv(name, os.environ.get(name, ""))
            else:
                patch.delenv(name, raising=False)
        yield


@pytest.fixture(scope="module")
def case_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cases")
    result = runner.invoke(app, ["synth", str(SYNTHETIC), "--out", str(folder), "--seed", "7", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["cases"] == SYNTHETIC
    (folder / "notes.toml").write_text('[tool]\nname = "not a case"\n')
    (folder / "broken.toml").write_text("schema = 1\n[scene\n")
    shutil.copy(ACCORD, folder / "no_solve.toml")
    return folder


def _batch(*arguments):
    result = runner.invoke(app, ["batch", *map(str, arguments), "--method", "crash3", "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


@pytest.fixture(scope="module")
def local(case_dir, tmp_path_factory):
    """The uninterrupted batch on one spawned worker process: its summary and rows. The worker runs
    without multi-output fusion, as do the runs in this process that its rows are compared with (its
    backend has started, so it keeps its XLA flags): fusion rounds some operations differently."""
    out = tmp_path_factory.mktemp("local") / "results"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(MULTI_OUTPUT_FUSION_VARIABLE, "off")
        summary = _batch(case_dir, "--out", out, "--workers", 1)
    return summary, read_results(out)


def _without_timing(rows):
    return [{k: v for k, v in row.items() if k not in TIMING} for row in rows]


def test_bad_files_are_rows_with_their_message_and_other_toml_is_skipped(local):
    summary, rows = local
    assert summary["cases"] == SYNTHETIC + 2
    assert summary["skipped"] == [
        {"file": "notes.toml", "reason": "no schema key and no [[vehicles]]: not a case file"}
    ]
    assert (summary["solved"], summary["failed"], summary["not_converged"]) == (SYNTHETIC, 2, 0)
    by_case = {row["case"]: row for row in rows}
    assert "notes.toml" not in by_case
    broken = by_case["broken.toml"]
    assert broken["status"] == "failed"
    assert broken["message"].startswith("broken.toml: not valid TOML: Expected ']'")
    no_solve = by_case["no_solve.toml"]
    assert no_solve["status"] == "failed"
    assert no_solve["message"].startswith("solve: the case has no [solve] section")
    assert no_solve["vehicle_1_impact_speed_mps"] is None
    assert no_solve["sha256"] == hashlib.sha256(ACCORD.read_bytes()).hexdigest()


def test_rows_carry_the_estimate_and_the_truth_and_compile_once_per_structure(local, case_dir):
    _, rows = local
    synthetic = [row for row in rows if row["case"].startswith("synthetic_")]
    assert len(synthetic) == SYNTHETIC
    assert len({row["structure"] for row in synthetic}) == 1
    assert len({row["worker"] for row in synthetic}) == 1
    for row in synthetic:
        data = tomllib.loads((case_dir / row["case"]).read_text())
        assert row["method"] == "crash3" and row["status"] == "solved"
        assert row["vehicle_1_id"] == "vehicle_1" and row["vehicle_2_id"] == "vehicle_2"
        for n in (1, 2):
            assert row[f"vehicle_{n}_true_impact_speed_mps"] == data["solve"]["truth"][f"speed.vehicle_{n}"]
            assert row[f"vehicle_{n}_impact_speed_mps"] > 0.0
            assert row[f"vehicle_{n}_impact_speed_lo_mps"] is None  # crash3 gives no interval
    compiling = sorted(row["compile_time_s"] for row in synthetic)
    # One case compiled the structure; the other nine reused its code.
    assert compiling[-1] > 1.0
    assert compiling[-2] < 0.05 * compiling[-1]


def test_an_interrupted_batch_resumed_gives_the_uninterrupted_results(local, case_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(engine, "CRASH3_CHUNK_CASES", TEST_CHUNK)
    out = tmp_path / "results"
    calls = []

    def interrupt(done, total):
        calls.append(done)
        if len(calls) == 3:  # the start, the unreadable file's part, the first chunk
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_batch(case_dir, out, "crash3", workers=0, on_progress=interrupt)
    assert len(list(out.glob("part-*.parquet"))) == 2
    (out / ".part-000003.4242.tmp").write_bytes(b"a part cut off by the kill")
    summary = _batch(case_dir, "--out", out, "--workers", 0)
    assert summary["resumed"] == 1 + TEST_CHUNK
    assert summary["solved"] == SYNTHETIC and summary["failed"] == 2
    assert not list(out.glob(".part-*"))
    assert _without_timing(read_results(out)) == _without_timing(local[1])
    again = _batch(case_dir, "--out", out, "--workers", 0)
    assert again["resumed"] == SYNTHETIC + 2


def test_a_changed_case_file_is_solved_again(case_dir, tmp_path):
    folder = tmp_path / "cases"
    shutil.copytree(case_dir, folder)
    out = tmp_path / "results"
    first = _batch(folder, "--out", out, "--workers", 0)
    assert first["resumed"] == 0
    (folder / "broken.toml").write_text("schema = 1\n")
    second = _batch(folder, "--out", out, "--workers", 0)
    assert second["resumed"] == SYNTHETIC + 1
    row = next(r for r in read_results(out) if r["case"] == "broken.toml")
    assert row["status"] == "failed"
    assert row["message"] == (
        "broken.toml: scene: required field is missing; broken.toml: vehicles: required field is missing"
    )


def test_dask_cluster_gives_the_local_results(local, case_dir, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        summary = _batch(case_dir, "--out", tmp_path / "results", "--scheduler", cluster.scheduler_address)
    assert summary["workers"] == 1
    assert _without_timing(read_results(tmp_path / "results")) == _without_timing(local[1])


def _row(case, status, speeds=None, intervals=None, truth=None, fit_ok=True):
    row = {"case": case, "sha256": "0" * 64, "status": status, "message": "", "method": "optax", "name": case}
    for n in (1, 2):
        row[f"vehicle_{n}_id"] = f"car_{n}"
        if speeds is not None:
            row[f"vehicle_{n}_impact_speed_mps"] = speeds[n - 1]
        if intervals is not None:
            row[f"vehicle_{n}_impact_speed_lo_mps"], row[f"vehicle_{n}_impact_speed_hi_mps"] = intervals[
                n - 1
            ]
        if truth is not None:
            row[f"vehicle_{n}_true_impact_speed_mps"] = truth[n - 1]
    row.update(wall_time_s=1.0, compile_time_s=0.0, fit_ok=fit_ok)
    return row


def test_score_counts_errors_and_coverage_of_a_hand_made_table(tmp_path):
    rows = [
        _row("a.toml", "solved", (10.5, 19.0), ((9.8, 11.2), (18.5, 19.5)), (10.0, 20.0)),  # +5 %, -5 %
        _row("b.toml", "solved", (15.0, 24.0), ((14.0, 16.0), (22.0, 26.0)), (15.0, 20.0)),  # 0 %, +20 %
        _row("c.toml", "not_converged", (30.0, 30.0), ((29.0, 31.0), (29.0, 31.0)), (10.0, 10.0)),
        _row("d.toml", "failed"),
        # Converged where the evidence does not fit (another basin): failed, and not scored.
        _row("e.toml", "solved", (30.0, 5.0), ((29.0, 31.0), (4.0, 6.0)), (10.0, 20.0), fit_ok=False),
    ]
    write_part(tmp_path, 1, rows)
    result = runner.invoke(app, ["score", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    score = json.loads(result.stdout)
    assert (score["cases"], score["solved"], score["failed"]) == (5, 2, 3)
    assert (score["not_converged"], score["misfit"], score["errors"]) == (1, 1, 1)
    assert score["misfits"] == [{"case": "e.toml", "name": "e.toml"}]
    # Intervals holding the truth: a.toml's first, b.toml's first; not a.toml's second (18.5-19.5
    # against 20) nor b.toml's second (22-26 against 20). The not-converged and misfit cases do not
    # count.
    assert score["coverage_95"] == 0.5
    # |errors| 5, 5, 0, 20 %: median 5 %; 90th percentile, linear between the 3rd and 4th of the
    # sorted values at 0.9 * 3 = 2.7: 5 + 0.7 * 15 = 15.5 %.
    assert score["median_abs_error_pct"] == pytest.approx(5.0)
    assert score["p90_abs_error_pct"] == pytest.approx(15.5)
    assert score["mean_error_pct"] == pytest.approx(5.0)
    assert score["worst"][0] == {"case": "b.toml", "name": "b.toml", "vehicle": "car_2", "error_pct": 20.0}
    table = runner.invoke(app, ["score", str(tmp_path)])
    assert table.exit_code == 0 and "b.toml" in table.stdout and "50.0 % of 4" in table.stdout
    assert "does not fit (not scored): e.toml" in table.stdout


def test_score_refuses_results_without_truth_and_a_folder_without_results(tmp_path):
    write_part(tmp_path, 1, [_row("a.toml", "solved", (10.0, 20.0))])
    result = runner.invoke(app, ["score", str(tmp_path), "--json"])
    assert result.exit_code == 2 and result.stdout == ""
    assert "no solved case records a truth" in result.stderr
    empty = runner.invoke(app, ["score", str(tmp_path / "none")])
    assert empty.exit_code == 2 and "no results" in empty.stderr


def test_a_damaged_part_file_is_named_and_nothing_is_solved_over_it(local, case_dir, tmp_path):
    out = tmp_path / "results"
    shutil.copytree(local[0]["results"], out)
    damaged = sorted(out.glob("part-*.parquet"))[0]
    damaged.write_bytes(damaged.read_bytes()[:100])
    before = sorted(p.name for p in out.iterdir())
    for arguments in (["batch", str(case_dir), "--out", str(out), "--method", "crash3"], ["score", str(out)]):
        result = runner.invoke(app, arguments)
        assert result.exit_code == 2 and result.stdout == "", arguments
        assert f"{damaged}: not a readable part file of batch results" in result.stderr
        assert "remove it" in result.stderr
    assert sorted(p.name for p in out.iterdir()) == before


def test_score_of_the_synthetic_crash3_batch(local, tmp_path):
    out = tmp_path / "results"
    shutil.copytree(local[0]["results"], out)
    score = json.loads(runner.invoke(app, ["score", str(out), "--json"]).stdout)
    assert (score["cases"], score["solved"], score["failed"]) == (SYNTHETIC + 2, SYNTHETIC, 2)
    assert score["estimates"] == 2 * SYNTHETIC
    assert score["coverage_95"] is None  # crash3 gives no interval
    assert 0.0 < score["median_abs_error_pct"] < 25.0
    assert score["p90_abs_error_pct"] >= score["median_abs_error_pct"]


def test_a_case_against_a_fixed_pole_is_a_row_of_one_vehicle():
    path = CASES / "pole_impact_example.toml"
    item = {
        "key": path.name,
        "sha256": "-",
        "text": path.read_text(),
        "structure": structure_key(tomllib.loads(path.read_text())),
    }
    (row,) = solve_chunk([item], "crash3")
    assert row["status"] == "solved", row["message"]
    assert (row["vehicle_1_id"], row["vehicle_2_id"]) == ("accord", "pole")
    truth = 40 / 3.6  # [solve.truth] "speed.accord" = "40 km/h"
    assert row["vehicle_1_true_impact_speed_mps"] == pytest.approx(truth, rel=1e-12)
    assert row["vehicle_1_impact_speed_mps"] == pytest.approx(truth, rel=0.05)
    assert row["vehicle_2_impact_speed_mps"] is None and row["vehicle_2_true_impact_speed_mps"] is None
    score = score_results([row])
    assert (score.solved, score.estimates) == (1, 1)


def test_synthetic_cases_are_reproducible_realistic_and_record_their_truth(case_dir):
    text = (case_dir / "synthetic_7_00000.toml").read_text()
    assert synthetic_case(7, 0) == text
    data = tomllib.loads(text)
    assert "simulation" not in data  # solved at the default step, not the evidence's 0.5 ms
    assert tuple(data["solve"]["unknowns"]) == UNKNOWNS and set(data["solve"]["truth"]) == set(UNKNOWNS)
    for path in sorted(case_dir.glob("synthetic_*.toml")):
        data = tomllib.loads(path.read_text())
        truth = data["solve"]["truth"]
        for n in (1, 2):
            assert SPEED_RANGE[0] <= truth[f"speed.vehicle_{n}"] <= SPEED_RANGE[1]
        problem = build_problem(parse_case(data, path.name))
        assert problem.crush_available and all(problem.case.vehicle(v).rest for v in problem.vehicle_ids)
        angle = abs(
            math.remainder(float(problem.known.direction[1] - problem.known.direction[0]), 2 * math.pi)
        )
        assert APPROACH_ANGLE_RANGE[0] - 1e-6 <= angle <= APPROACH_ANGLE_RANGE[1] + 1e-6


def test_the_structure_key_groups_cases_that_share_compiled_code(case_dir):
    one, two = (tomllib.loads((case_dir / f"synthetic_7_0000{i}.toml").read_text()) for i in (1, 2))
    intersection = tomllib.loads((CASES / "intersection_honda_crownvic.toml").read_text())
    # The same unknowns in the same slots and the default settings: one structure, named differently.
    assert structure_key(one) == structure_key(two) == structure_key(intersection)
    problems = [build_problem(parse_case(d, "case")) for d in (one, two, intersection)]
    assert problems[0].structure == problems[1].structure == problems[2].structure
    wider = {**one, "solve": {**one["solve"], "unknowns": [*one["solve"]["unknowns"], "mass.vehicle_1"]}}
    finer = {**one, "simulation": {"dt": "5 ms"}}
    assert len({structure_key(d) for d in (one, wider, finer)}) == 3
    assert build_problem(parse_case(wider, "wider")).structure != problems[0].structure


def test_chunks_keep_a_structure_together_and_spread_a_large_one():
    cases, _ = find_case_files(CASES)
    by_key = {}
    for case in cases:
        by_key.setdefault(case.structure, case)
    large, small = list(by_key.values())[:2]
    chunks = plan_chunks([large] * 20 + [small] * 3, workers=2)
    assert [len(c) for c in chunks] == [8, 8, 4, 2, 1]
    assert all(len({c.structure for c in chunk}) == 1 for chunk in chunks)
    assert [len(c) for c in plan_chunks([small] * 3, workers=1)] == [3]
    assert [len(c) for c in plan_chunks([large] * 70, workers=2, most=CRASH3_CHUNK_CASES)] == [32, 32, 6]
    # A crash3 chunk's trajectory options are one loop of that many cases.
    assert CRASH3_CHUNK_CASES == crash3.OPTION_CASES


def test_bad_arguments_exit_2_naming_them(case_dir, tmp_path):
    cases = [
        (["batch", str(tmp_path / "missing"), "--out", str(tmp_path / "r")], "no such folder or list file"),
        (["batch", str(case_dir), "--out", str(tmp_path / "r"), "--method", "newton"], "--method = 'newton'"),
        (["batch", str(case_dir), "--out", str(tmp_path / "r"), "--workers", "-1"], "--workers = -1"),
        (["batch", str(ACCORD), "--out", str(tmp_path / "r")], "a single case file"),
        (["synth", "0", "--out", str(tmp_path / "s")], "N = 0"),
    ]
    for arguments, message in cases:
        result = runner.invoke(app, arguments)
        assert result.exit_code == 2, arguments
        assert message in result.stderr, result.stderr


def test_a_list_file_names_cases_relative_to_itself(case_dir, tmp_path):
    listing = case_dir / "cases.txt"
    listing.write_text(
        "# two cases\nsynthetic_7_00001.toml\n\nnotes.toml  # not a case\nsynthetic_7_00001.toml\n"
    )
    cases, skipped = find_case_files(listing)
    assert [c.key for c in cases] == ["synthetic_7_00001.toml"]
    assert [name for name, _ in skipped] == ["notes.toml"]
    listing.unlink()


def test_a_worker_solves_on_one_thread(monkeypatch):
    # The worker's limits: XLA without its thread pool, and each solve's starts one after the other.
    monkeypatch.delenv(THREADS_VARIABLE, raising=False)
    assert solve_threads() == (os.cpu_count() or 1)
    limit_threads()
    assert os.environ[THREADS_VARIABLE] == "1" and solve_threads() == 1
    assert "--xla_cpu_multi_thread_eigen=false" in read_flags(os.environ["XLA_FLAGS"])


def test_methods_match_the_solver_and_importing_the_command_line_loads_no_jax():
    from invrecon.inverse import METHODS as SOLVER_METHODS

    assert METHODS == SOLVER_METHODS
    code = "import sys, invrecon.cli, invrecon.batch; print('jax' in sys.modules, 'pyarrow' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ
    )
    assert out.stdout.split() == ["False", "False"]


def test_the_crash3_estimates_of_a_chunk_together_are_each_cases_own(case_dir):
    # Three synthetic cases of one structure (their trajectory options in one loop, with the last
    # repeated to fill the rows) and the pole case (a structure of its own, the vehicle alone).
    paths = [*sorted(case_dir.glob("synthetic_*.toml"))[:3], CASES / "pole_impact_example.toml"]
    problems = [build_problem(load_case(path)) for path in paths]
    together = crash3_estimates(problems)
    for problem, estimate in zip(problems, together, strict=True):
        alone = crash3_estimate(problem)
        assert estimate.method == alone.method
        np.testing.assert_array_equal(estimate.trajectory_iterations, alone.trajectory_iterations)
        np.testing.assert_array_equal(estimate.trajectory_converged, alone.trajectory_converged)
        for field in ("impact_speed", "separation_velocity", "separation_yaw_rate", "delta_v"):
            expected = getattr(alone, field)
            np.testing.assert_allclose(getattr(estimate, field), expected, rtol=1e-10, atol=1e-12)
    # The cases' lanes stop at different iterations: the first to stop is held while the others go on.
    iterations = [int(np.max(e.trajectory_iterations)) for e in together[:3]]
    assert max(iterations) > min(iterations)


def test_compile_events_that_overlap_count_once(monkeypatch):
    # Each event is reported at its end; one that overlaps the one before (a compilation in another
    # thread) adds only the time outside it.
    clock = iter([10.0, 11.0, 20.0])
    monkeypatch.setattr(worker.time, "perf_counter", lambda: next(clock))
    monkeypatch.setattr(worker, "_compiling", [])
    event = "/jax/core/compile/backend_compile_duration"
    before = worker.compile_seconds()
    worker._on_event(event, 4.0)  # 6 to 10
    worker._on_event(event, 3.0)  # 8 to 11
    worker._on_event("/jax/other", 5.0)  # not a compile event
    worker._on_event(event, 1.0)  # 19 to 20
    assert worker.compile_seconds() - before == pytest.approx(6.0)
