"""robctl identify: reachset-conformant bounds (seed 001 §III-C) as a command and as a spec step."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from scipy.optimize import linprog

import robctl.identification as ident
from robctl.errors import SpecError
from robctl.pipeline import run_spec
from robctl.robots import load_robot
from robctl.spec import load_spec
from robctl.uncertainty import UncertaintySpec, build_uncertainty, load_uncertainty_file
from tests.helpers import PRIOR, TRUE_PAYLOAD_KG, identification_spec, synthetic_csv


@pytest.fixture(scope="module")
def step(tmp_path_factory):
    """Run the spec step once: collection runs, the identified set, the main run."""
    folder = tmp_path_factory.mktemp("ident")
    spec = folder / "ident.yaml"
    spec.write_text(yaml.safe_dump(identification_spec(), sort_keys=False))
    (result,) = run_spec(load_spec(spec), out_dir=folder / "runs").runs
    runs = folder / "runs"
    return {
        "folder": folder,
        "result": result,
        "train": sorted(runs.glob("ident-identify-train*.h5")),
        "validation": sorted(runs.glob("ident-identify-validation*.h5")),
        "set": next(runs.glob("ident-identified-*.yaml")),
    }


def payload_interval(uset) -> tuple[float, float]:
    """Payload mass interval (kg) of a set with a payload generator."""
    Z = uset.parameters
    j = Z.names.index("payload.mass")
    half = Z.generators[np.flatnonzero(Z.generators[:, j])[0], j]
    return Z.payload_mid_kg - abs(half), Z.payload_mid_kg + abs(half)


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_spec_step_covers_the_payload_range_and_logs_the_set(step):
    robot = load_robot("planar2")
    uset = load_uncertainty_file(step["set"], robot)
    lo, hi = payload_interval(uset)
    # the set covers the true range [1, 3] kg up to noise, and is not much wider
    assert lo <= TRUE_PAYLOAD_KG[0] + 0.02 and hi >= TRUE_PAYLOAD_KG[1] - 0.02
    assert lo >= TRUE_PAYLOAD_KG[0] - 0.1 and hi <= TRUE_PAYLOAD_KG[1] + 0.1
    # half-sample torque alignment and filtering leave only noise-sized disturbance
    assert np.all(uset.disturbance.radius < 0.6)
    prov = uset.provenance
    assert prov["training_containment"] == 1.0 and prov["validation_containment"] >= 0.99
    assert prov["norm"] == 1 and prov["safety_factor"] == 1.0 and prov["solver"]["status"] == "Optimal"
    assert len(prov["data"]) == 4 and len(prov["validation_data"]) == 3
    for entry in prov["data"]:
        assert entry["sha256"] == hashlib.sha256(Path(entry["file"]).read_bytes()).hexdigest()
    result = step["result"]
    assert result.status == "ok" and result.summary["plant_in_set"]  # 2.5 kg is inside [1, 3]
    with h5py.File(result.path) as f:
        logged = json.loads(f["uncertainty"].attrs["provenance"])
        assert logged["objective"] == pytest.approx(prov["objective"])
        assert list(f["uncertainty"].attrs["generator_names"]) == ["payload.mass"]
        np.testing.assert_allclose(f["uncertainty"].attrs["theta_center"], uset.parameters.center)


def test_identified_file_is_usable_as_uncertainty_from(step):
    robot = load_robot("planar2")
    built = build_uncertainty(UncertaintySpec.model_validate({"from": str(step["set"])}), robot)
    direct = load_uncertainty_file(step["set"], robot)
    np.testing.assert_array_equal(built.parameters.generators, direct.parameters.generators)
    assert built.provenance["method"].startswith("robctl identify")


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_cli_report_json_out_and_plot(step, cli, tmp_path):
    prior = tmp_path / "prior.yaml"
    prior.write_text(yaml.safe_dump(PRIOR))
    out, png = tmp_path / "bounds.yaml", tmp_path / "fig6.png"
    args = [*step["train"], "--structure", prior, "--out", out, "--plot", png, "--json", "--test-end", "3"]
    for path in step["validation"]:
        args += ["--validate", path]
    result = cli("identify", *args)
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["robot"] == "planar2" and report["training"]["contained_fraction"] == 1.0
    assert report["validation"]["contained_fraction"] >= 0.99
    [payload] = report["generators"]
    assert payload["unit"] == "kg" and (payload["prior_lower"], payload["prior_upper"]) == (0.0, 5.0)
    assert payload["lower"] < 1.05 and payload["upper"] > 2.95
    assert len(report["mean_width"]) == 2 and all(w > 0 for w in report["mean_width"])
    # test-end table: the first quarter of the data holds the 1 kg plant only, the full fit all
    first, *_, last = report["test_end"]
    assert first["samples"] < last["samples"] == report["samples"]
    assert first["contained_fraction_all"] < 0.9 and last["contained_fraction_all"] == 1.0
    pngs = [tmp_path / f"fig6-{Path(p).stem}.png" for p in step["train"]]  # one band plot per data file
    assert len(pngs) > 1 and all(p.read_bytes()[:4] == b"\x89PNG" for p in pngs)
    first_png = pngs[0].read_bytes()
    again = cli("identify", *step["train"], "--structure", prior, "--plot", png)
    assert again.exit_code == 0, again.stderr
    assert pngs[0].read_bytes() == first_png  # never overwritten: the second plots are fig6-<file>-1.png
    assert (tmp_path / f"fig6-{Path(step['train'][0]).stem}-1.png").read_bytes()[:4] == b"\x89PNG"
    # the written set, checked independently of the solver: every training sample inside
    check = cli("identify", "--check", out, *step["train"], "--json")
    assert check.exit_code == 0, check.stderr
    assert json.loads(check.stdout)["contained_fraction"] == 1.0
    # the human-readable report names the pieces
    text = cli("identify", *step["train"], "--structure", prior, "--test-end", "0")
    assert text.exit_code == 0 and "payload mass" in text.stdout and "per joint" in text.stdout


def test_check_reports_samples_outside_a_shrunken_set(step, cli, tmp_path):
    data = yaml.safe_load(step["set"].read_text())
    data["disturbance"]["radius"] = [0.0, 0.0]
    for g in data["parameters"]["generators"]:
        g["column"] = {k: 0.5 * v for k, v in g["column"].items()}
    shrunk = tmp_path / "shrunk.yaml"
    shrunk.write_text(yaml.safe_dump(data))
    result = cli("identify", "--check", shrunk, *step["train"], "--json")
    assert result.exit_code == 1
    report = json.loads(result.stdout)
    assert report["contained_fraction"] < 0.5 and report["worst"][0]["excess"] > 0
    assert report["worst"][0]["excess"] == pytest.approx(max(report["max_excess"]))


def test_containment_is_checked_on_the_set_not_assumed(step):
    robot = load_robot("planar2")
    samples = ident.prepare_samples(step["train"], robot, ident.DerivativeFilter())
    uset = load_uncertainty_file(step["set"], robot)
    assert ident.check_conformance(uset, robot, samples)["contained_fraction"] == 1.0
    assert ident.check_conformance(uset.inflate(0.9), robot, samples)["contained_fraction"] < 1.0


def problem_from(step, structure_name: str, samples: int):
    robot = load_robot("planar2")
    data = ident.prepare_samples(step["train"], robot, ident.DerivativeFilter()).head(samples)
    structure = (
        ident.box_structure(robot)
        if structure_name == "box"
        else ident.structure_from_spec(UncertaintySpec.model_validate(PRIOR), robot, None)
    )
    Y = ident.regressor_stack(robot, data)
    return ident.build_problem(Y, data.tau, structure)


def independent_lp(prob, cost_w: np.ndarray):
    """scipy/HiGHS on the plain SI formulation (no scaling, no whitening): min cost_w·(r, d_r)."""
    M, n, k = prob.shape
    Z, A = prob.Z.reshape(-1, k), np.abs(prob.Z).reshape(-1, k)
    E = np.tile(np.eye(n), (M, 1))
    b = prob.b.ravel()
    # −(Z c − d_c + |Z| r + d_r) ≤ −b ;  −(−Z c + d_c + |Z| r + d_r) ≤ b
    A_ub = np.vstack([np.hstack([-Z, -A, E, -E]), np.hstack([Z, -A, -E, -E])])
    b_ub = np.r_[-b, b]
    prior = [
        (np.r_[np.eye(k)[j], -np.eye(k)[j], np.zeros(2 * n)], prob.lower[j])
        for j in range(k)
        if np.isfinite(prob.lower[j])
    ]
    for row, lo in prior:  # c_j − r_j ≥ lower_j
        A_ub, b_ub = np.vstack([A_ub, -row]), np.r_[b_ub, -lo]
    cost = np.r_[np.zeros(k), cost_w[:k], np.zeros(n), cost_w[k:]]
    bounds = [(None, None)] * k + [(0, None)] * k + [(None, None)] * n + [(0, None)] * n
    res = linprog(cost, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
    assert res.status == 0, res.message
    return res


def test_lp_by_constraint_generation_equals_the_full_lp(step):
    prob = problem_from(step, "box", 1500)  # planar2, box over 26 parameters: 6000 rows
    M, n, k = prob.shape
    generation = ident.solve_conformance(prob, 1, "generation")
    full = ident.solve_conformance(prob, 1, "full")
    assert generation.rows < 0.25 * full.rows
    assert generation.objective == pytest.approx(full.objective, rel=1e-6)
    width_cost = 2.0 * np.r_[np.abs(prob.Z).sum(axis=(0, 1)), np.full(n, M)]
    res = independent_lp(prob, width_cost)
    assert generation.objective == pytest.approx(res.fun, rel=1e-6)


def test_qp_by_constraint_generation_equals_the_full_qp_and_is_optimal(step):
    prob = problem_from(step, "box", 1500)
    M, n, k = prob.shape
    generation = ident.solve_conformance(prob, 2, "generation")
    full = ident.solve_conformance(prob, 2, "full")
    assert generation.objective == pytest.approx(full.objective, rel=1e-6)
    lp = ident.solve_conformance(prob, 1)
    assert generation.objective < ident.conformance_objective(prob, lp, 2)  # the LP optimum is not the QP's
    # first-order optimality over all rows: no feasible point has a lower linearised cost
    A = np.abs(prob.Z)
    w = A @ generation.r + generation.d_r  # (M, n) half-widths
    grad = 8.0 * np.r_[np.einsum("mi,mij->j", w, A), w.sum(axis=0)]
    value = grad @ np.r_[generation.r, generation.d_r]
    assert independent_lp(prob, grad).fun >= value * (1 - 1e-6)


def test_safety_factor_enlarges_the_set(step):
    robot = load_robot("planar2")
    samples = ident.prepare_samples(step["train"], robot, ident.DerivativeFilter()).head(800)
    structure = ident.structure_from_spec(UncertaintySpec.model_validate(PRIOR), robot, None)
    one = ident.identify(robot, samples, structure, ident.FitOptions(structure=PRIOR))
    two = ident.identify(robot, samples, structure, ident.FitOptions(structure=PRIOR, safety_factor=2.0))
    np.testing.assert_allclose(two.uset.parameters.generators, 2 * one.uset.parameters.generators)
    np.testing.assert_allclose(two.uset.disturbance.radius, 2 * one.uset.disturbance.radius)
    np.testing.assert_allclose(two.uset.parameters.center, one.uset.parameters.center)


@pytest.mark.parametrize("method", ["butterworth", "savgol"])
def test_zero_phase_derivatives(method, tmp_path):
    dt, w = 0.004, 2.0
    t = np.arange(2000) * dt
    q = np.c_[np.sin(w * t), 0.5 * np.cos(1.3 * w * t)]
    raw = ident.RawData(tmp_path, "", t, q, q.copy())
    filt = ident.DerivativeFilter(method=method, cutoff_hz=5.0)
    tt, qf, dq, ddq, tau = ident.estimate_derivatives(raw, filt)
    assert tt[0] == pytest.approx(0.8) and tt.size == 2000 - 2 * 200  # 4/cutoff trimmed at each end
    np.testing.assert_allclose(dq[:, 0], w * np.cos(w * tt), atol=2e-3)
    np.testing.assert_allclose(ddq[:, 0], -(w**2) * np.sin(w * tt), atol=1e-2)
    np.testing.assert_allclose(ddq[:, 1], -0.5 * (1.3 * w) ** 2 * np.cos(1.3 * w * tt), atol=2e-2)
    np.testing.assert_allclose(tau, qf, atol=1e-12)  # the torque goes through the same filter


def test_csv_input_recovers_a_known_payload(cli, tmp_path):
    data = synthetic_csv(tmp_path / "data.csv", payload_kg=2.0)
    prior = tmp_path / "prior.yaml"
    prior.write_text(yaml.safe_dump(PRIOR))
    result = cli("identify", data, "--robot", "planar2", "--structure", prior, "--json", "--norm", "2")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    [payload] = report["generators"]
    assert payload["lower"] <= 2.0 <= payload["upper"] and payload["upper"] - payload["lower"] < 0.1
    assert report["training"]["contained_fraction"] == 1.0 and report["norm"] == 2


def test_disturbance_only_structure(cli, tmp_path):
    data = synthetic_csv(tmp_path / "data.csv", payload_kg=1.0)
    structure = tmp_path / "none.yaml"
    structure.write_text(yaml.safe_dump({"disturbance": {"bound": 100.0}}))
    result = cli("identify", data, "--robot", "planar2", "--structure", structure, "--json", "--test-end", "0")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["generators"] == [] and report["training"]["contained_fraction"] == 1.0
    assert max(d["upper"] - d["lower"] for d in report["disturbance"]) > 1.0  # the payload, as disturbance


def bad_input(kind: str, step, tmp_path: Path) -> list:
    if kind == "no torque":
        return [synthetic_csv(tmp_path / "d.csv", 1.0, n_tau=0), "--robot", "planar2"]
    if kind == "joint count":
        return [synthetic_csv(tmp_path / "d.csv", 1.0, n_q=3, n_tau=3), "--robot", "planar2"]
    if kind == "run of another robot":
        return [step["train"][0], "--robot", "ur5"]
    if kind == "too few samples":
        return [synthetic_csv(tmp_path / "d.csv", 1.0, rows=150), "--robot", "planar2"]
    if kind == "infeasible prior":
        prior = tmp_path / "tight.yaml"
        prior.write_text(
            yaml.safe_dump({"payload": {"link": "tool", "mass": [0.0, 0.5]}, "disturbance": {"bound": 0.0}})
        )
        return [*step["train"], "--structure", prior]
    if kind == "norm":
        return [step["train"][0], "--norm", "3"]
    raise AssertionError(kind)


@pytest.mark.parametrize(
    "kind, message",
    [
        ("no torque", "no torque columns"),
        ("joint count", "robot planar2 has 2 joints"),
        ("run of another robot", "but robot ur5 has 6 joints"),
        ("too few samples", "too few samples"),
        ("infeasible prior", "infeasible prior"),
        ("norm", "--norm"),
    ],
)
def test_bad_input_exits_2_with_a_clear_message(kind, message, step, cli, tmp_path):
    result = cli("identify", *bad_input(kind, step, tmp_path))
    assert result.exit_code == 2
    assert message in result.stderr and "Traceback" not in result.stderr


def test_identification_section_is_validated_with_its_line(write_spec, cli):
    spec = identification_spec()
    spec["identification"]["repeat"] = 2  # misspelt `repeats`
    result = cli("validate", write_spec(spec))
    assert result.exit_code == 2 and "identification.repeat" in result.stderr


def test_infeasible_prior_in_a_spec_names_the_fit(tmp_path):
    spec = identification_spec()
    spec["identification"]["plants"] = [{"payload": 3.0}]
    spec["identification"]["validation_plants"] = 0
    spec["identification"]["fit"]["structure"] = {
        "payload": {"link": "tool", "mass": [0.0, 0.5]},
        "disturbance": {"bound": 0.0},
    }
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    with pytest.raises(SpecError, match="infeasible prior") as err:
        run_spec(load_spec(path), out_dir=tmp_path / "runs")
    assert err.value.path.startswith("identification.fit")


def test_collection_errors_point_at_the_identification_section(tmp_path):
    spec = identification_spec()
    spec["identification"]["excitation"]["offset"] = [0.0, 0.0, 0.0]  # planar2 has 2 joints
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    with pytest.raises(SpecError) as err:
        run_spec(load_spec(path), out_dir=tmp_path / "runs")
    assert err.value.path == "identification.excitation.offset" and err.value.line is not None


# -- long recordings: the chunked problem (bounded memory) ----------------------------------------------------------


def chunked_and_whole(step, samples: int = 600):
    """(in-memory problem, the same as a ChunkedProblem of 97-sample chunks, the samples) on planar2, box."""
    from robctl.identification.stream import ChunkedProblem

    robot = load_robot("planar2")
    data = ident.prepare_samples(step["train"], robot, ident.DerivativeFilter()).head(samples)
    structure = ident.box_structure(robot)
    whole = ident.build_problem(ident.regressor_stack(robot, data), data.tau, structure)
    chunked = ChunkedProblem(robot, data.q, data.dq, data.ddq, data.tau, structure, chunk=97)
    return whole, chunked, data


def test_regressor_stack_of_a_chunk_is_the_rows_of_the_whole_stack(step):
    from robctl.identification.stream import SampleRows

    robot = load_robot("planar2")
    data = ident.prepare_samples(step["train"], robot, ident.DerivativeFilter()).head(300)
    whole = ident.regressor_stack(robot, data)
    part = ident.regressor_stack(robot, SampleRows(data.q[100:200], data.dq[100:200], data.ddq[100:200]))
    assert np.array_equal(part, whole[100:200])


@pytest.mark.parametrize("norm", [1, 2])
def test_chunked_problem_has_the_optimum_of_the_whole_problem(step, norm):
    whole, chunked, _ = chunked_and_whole(step)
    assert chunked.shape == whole.shape
    a, b = ident.solve_conformance(whole, norm), ident.solve_conformance(chunked, norm)
    assert b.status == "Optimal" and b.passes >= 1
    assert b.objective == pytest.approx(a.objective, rel=1e-9)
    assert np.array_equal(a.excited, b.excited) and a.identifiable == b.identifiable
    assert b.objective == pytest.approx(ident.conformance_objective(whole, b, norm), rel=1e-12)
    ident.enforce_containment(chunked, b)
    e = whole.b - whole.Z @ b.c + b.d_c
    assert np.all(np.abs(e) <= np.abs(whole.Z) @ b.r + b.d_r)  # the chunked adjustment contains every sample


def test_chunked_test_end_table_is_the_whole_problems(step):
    whole, chunked, _ = chunked_and_whole(step)
    a, b = ident.solve_conformance(whole, 1), ident.solve_conformance(chunked, 1)
    ident.enforce_containment(whole, a)
    ident.enforce_containment(chunked, b)
    rows_a = ident.end_of_testing_table(whole, 1, 3, a)
    rows_b = ident.end_of_testing_table(chunked, 1, 3, b)
    assert [r["samples"] for r in rows_a] == [r["samples"] for r in rows_b]
    for ra, rb in zip(rows_a, rows_b):
        assert rb["total_width_mean"] == pytest.approx(ra["total_width_mean"], rel=1e-7)
        assert rb["mean_width"] == pytest.approx(ra["mean_width"], rel=1e-7)
        assert rb["contained_fraction_all"] == pytest.approx(ra["contained_fraction_all"], abs=2e-3)


def test_a_long_recording_is_fitted_without_its_regressor_stack(step, monkeypatch, tmp_path):
    """Past IN_MEMORY_SAMPLES no call builds more than a chunk's regressors; the set and checks are the same."""
    from robctl.identification import data as data_module
    from robctl.identification import fit, report, stream

    robot = load_robot("planar2")
    train = ident.prepare_samples(step["train"], robot, ident.DerivativeFilter()).head(900)
    options = ident.FitOptions(structure="box", norm=1, test_end_levels=2)
    whole = ident.identify(robot, train, ident.box_structure(robot), options)
    sizes, real = [], data_module.regressor_stack

    def recording(robot_, samples):
        sizes.append(samples.q.shape[0])
        return real(robot_, samples)

    monkeypatch.setattr(data_module, "regressor_stack", recording)
    monkeypatch.setattr(fit, "regressor_stack", recording)
    monkeypatch.setattr(report, "regressor_stack", recording)
    for module in (fit, report, stream):
        monkeypatch.setattr(module, "IN_MEMORY_SAMPLES", 200)
    monkeypatch.setattr(stream, "CHUNK_SAMPLES", 128)
    monkeypatch.setattr(report, "CHUNK_SAMPLES", 128)
    monkeypatch.setattr(fit, "CHUNK_SAMPLES", 128)
    chunked = ident.identify(robot, train, ident.box_structure(robot), options)
    assert sizes and max(sizes) <= 128
    assert chunked.solution.objective == pytest.approx(whole.solution.objective, rel=1e-9)
    assert chunked.report["training"]["contained_fraction"] == 1.0
    for got, want in zip(chunked.training_interval, whole.training_interval):
        assert got == pytest.approx(want, rel=1e-6, abs=1e-6)
    assert len(chunked.report["test_end"]) == len(whole.report["test_end"]) == 2
    sizes.clear()
    check = ident.check_conformance(chunked.uset, robot, train)
    assert max(sizes) <= 128 and check["contained_fraction"] == 1.0


def test_regressor_cache_is_read_back_identically(step, tmp_path):
    from robctl.identification.stream import ChunkedProblem

    whole, chunked, data = chunked_and_whole(step, 300)
    cached = ChunkedProblem(chunked.robot, data.q, data.dq, data.ddq, data.tau, chunked.structure, 97, tmp_path)
    first = [block for block in (cached.block(s, e) for s, e in cached.ranges())]
    assert sorted(p.name for p in tmp_path.iterdir())[:2] == ["Y-0-97.npy", "Y-194-291.npy"]
    again = [cached.block(s, e) for s, e in cached.ranges()]
    for (Y1, Z1, b1), (Y2, Z2, b2) in zip(first, again):
        assert np.array_equal(Y1, Y2) and np.array_equal(Z1, Z2) and np.array_equal(b1, b2)
    assert np.array_equal(np.concatenate([Z for _, Z, _ in again]), whole.Z)
    assert np.array_equal(np.concatenate([b for _, _, b in again]), whole.b)


@pytest.mark.slow
def test_violation_checks_on_a_dask_cluster_give_the_local_fit(step):
    """A LocalCluster of two worker processes runs the chunk passes; the fit is the local one."""
    distributed = pytest.importorskip("distributed")
    whole, chunked, data = chunked_and_whole(step, 400)
    local = ident.solve_conformance(chunked, 1)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        from robctl.identification.stream import ChunkedProblem

        remote = ChunkedProblem(
            chunked.robot, data.q, data.dq, data.ddq, data.tau, chunked.structure, 97, client=client
        )
        on_cluster = ident.solve_conformance(remote, 1)
        robot = load_robot("planar2")
        result = ident.identify(
            robot, data, ident.box_structure(robot), ident.FitOptions(structure="box", norm=1), scheduler=client
        )
    assert on_cluster.objective == local.objective  # the same chunk functions on the same data
    assert result.solution.objective == pytest.approx(ident.solve_conformance(whole, 1).objective, rel=1e-9)
    assert result.report["training"]["contained_fraction"] == 1.0


@pytest.mark.slow  # a Dask client waiting for a scheduler that is not there
def test_an_unreachable_scheduler_is_exit_2_naming_the_option(step, cli, tmp_path):
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        result = cli(
            "identify",
            step["train"][0],
            "--robot",
            "planar2",
            "--structure",
            "box",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--test-end",
            "0",
        )
    assert result.exit_code == 2
    assert "--scheduler" in result.stderr and "Dask scheduler" in result.stderr
