"""``granlmp demo impurity``: the quick study runs and its report says what its JSON holds;
flags replace numbers; the plain ``granlmp demo`` command line is unchanged."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from granlmp.cli import main
from granlmp.workflow import demo_impurity_report as rep
from granlmp.workflow.demo_impurity import State, StatePlan
from granlmp.workflow.run_summary import RunSummary, SweepRow

# ------------------------------------------------------------- the command line


def _recorder(calls: list) -> object:
    def run(out: Path, **kw: object) -> Path:
        calls.append((out, kw))
        return Path(out) / "report.md"
    return run


@pytest.mark.parametrize("argv, out, quick", [
    (["demo"], "granlmp-demo", False),
    (["demo", "--quick", "--out", "d", "--json"], "d", True),
])
def test_plain_demo_command_is_unchanged(monkeypatch, capsys, argv, out, quick):
    # what `granlmp demo [--quick]` has always passed to run_demo
    calls: list = []
    monkeypatch.setattr("granlmp.workflow.demo.run_demo", _recorder(calls))
    monkeypatch.setattr("granlmp.workflow.demo_impurity.run_impurity_demo",
                        _recorder(["impurity study called"]))
    assert main(argv) == 0
    assert calls == [(Path(out), {"quick": quick, "engines": ["edmd", "lammps"],
                                  "workers": None, "force": False,
                                  "progress": "--json" not in argv})]


def test_demo_impurity_dispatches(monkeypatch, capsys):
    calls: list = []
    monkeypatch.setattr("granlmp.workflow.demo_impurity.run_impurity_demo", _recorder(calls))
    monkeypatch.setattr("granlmp.workflow.demo.run_demo", _recorder(["self study called"]))
    assert main(["demo", "impurity", "--quick", "--engines", "edmd"]) == 0
    assert calls == [(Path("granlmp-demo-impurity"),
                      {"quick": True, "engines": ["edmd"], "workers": None,
                       "force": False, "progress": True})]


def test_demo_unknown_study_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["demo", "impurities"])
    assert exc.value.code == 2
    assert "impurity" in capsys.readouterr().err


# ------------------------------------------------------- flags replace numbers
THEORY = {"D": 0.12, "D_sonine2_a2": 0.119, "D_enskog": 0.12, "phi": 0.53}


def _study(result: RunSummary, theory: dict) -> rep.Study:
    from granlmp.scene import Scene

    st = State(0.1, 1.0, 0.9, 2.0)
    scene = Scene.from_dict({"dim": 3, "n_particles": 300, "packing_fraction": 0.1,
                             "alpha": 0.9, "tracers": {"kind": "impurity", "count": 2,
                                                       "mass_ratio": 2.0}}, warn=False)
    row = SweepRow(st.point(), "edmd", "runs/x", result)
    return rep.Study([StatePlan(st, scenes={"edmd": scene})], {(st, "edmd"): row},
                     {st: theory}, ["edmd"], quick=True, target=0.2, cpu_budget_s=8.0)


def _d_cells(study: rep.Study) -> list[str]:
    line = rep.results_table(study).splitlines()[2]
    return [c.strip() for c in line.split("|")[6:9]]


def test_numbers_when_nothing_is_flagged():
    r = RunSummary(engine="edmd", D_einstein=0.1321, D_einstein_err=0.0013, diffusive=True)
    # 0.1321/0.12 = 1.1008, 0.0013/0.12 = 0.0108
    assert _d_cells(_study(r, THEORY)) == ["0.1321 ± 0.0013", "1.101 ± 0.011",
                                           "1.101 ± 0.011"]


def test_non_diffusive_window_shows_the_flag_not_a_number():
    r = RunSummary(engine="edmd", D_einstein=0.1321, D_einstein_err=0.0013, diffusive=False,
                   flags=["non_diffusive_window"])
    study = _study(r, THEORY)
    assert _d_cells(study) == ["non_diffusive_window"] * 3
    assert "non_diffusive_window" in rep.headline_table(study)
    assert "1.101" not in rep.headline_table(study) + rep.results_table(study)
    assert any("non_diffusive_window" in n for n in rep._notes(study))


def test_theory_without_an_answer_shows_the_flag_not_a_number():
    r = RunSummary(engine="edmd", D_einstein=0.1321, D_einstein_err=0.0013, diffusive=True)
    study = _study(r, {**THEORY, "D_enskog": math.nan})
    assert _d_cells(study) == ["theory_breakdown"] * 3
    assert "theory_breakdown" in rep.headline_table(study)
    assert rep.figure_points(study, study.plans[0].state, "edmd") is None


def test_impurity_values_are_quoted_in_the_tracer_limit():
    # the correction's own record (to_tracer_limit, granlmp.theory.tracer_limit) is the
    # reference: the report quotes D0* and phi corrected to one impurity, not the raw run
    from granlmp.theory.tracer_limit import to_tracer_limit, tracer_correction

    c = tracer_correction(3, 0.1, 0.9, n_fluid=300, n_impurities=28, mass_ratio=2.0)
    t = to_tracer_limit(c, 0.1321, 0.0013, None, None, 0.53, 0.004, 0.12)
    assert abs(c.D_factor - 1.0) > 0.01  # a correction the test can see
    r = RunSummary(engine="edmd", D_einstein=0.1321, D_einstein_err=0.0013, diffusive=True,
                   phi_measured=0.53, phi_measured_err=0.004, tracer_limit=t.to_dict())
    d, phi = rep.quoted(r), rep.quoted(r, "phi_measured")
    assert d.value == pytest.approx(t.D_einstein, rel=1e-12)
    assert d.err == pytest.approx(t.D_einstein_err, rel=1e-12)
    assert phi.value == pytest.approx(t.phi, rel=1e-12)
    assert phi.err == pytest.approx(t.phi_err, rel=1e-12)
    assert _d_cells(_study(r, THEORY))[0] == f"{t.D_einstein:.4g} ± {t.D_einstein_err:.2g}"


# ------------------------------------------------------------- the CPU budget
def _costed_plan(mass_ratio: float, per_replica_s: float, replicas: int,
                 edmd_per_replica_s: float = 0.0) -> StatePlan:
    from types import SimpleNamespace

    from granlmp.scene import Scene

    scene = Scene.from_dict({"dim": 3, "n_particles": 300, "packing_fraction": 0.1,
                             "alpha": 0.9, "n_replicas": replicas,
                             "tracers": {"kind": "impurity", "count": 2,
                                         "mass_ratio": mass_ratio}}, warn=False)
    cost = {e: SimpleNamespace(engine_s=c * replicas, analysis_s=1.0)
            for e, c in (("lammps", per_replica_s), ("edmd", edmd_per_replica_s))}
    plan = SimpleNamespace(scene=scene, cost=cost, probe=None,
                           predicted_cpu_s={e: c.engine_s + 1.0 for e, c in cost.items()})
    return StatePlan(State(0.1, 1.0, 0.9, mass_ratio), plan=plan)  # type: ignore[arg-type]


def test_cut_engine_runs_the_cheapest_states_within_its_budget():
    from granlmp.workflow.demo_impurity import allocate

    # minimum runs (4 replicas + 1 s analysis): 5, 9, 41 and 401 CPU s; budget 100
    plans = [_costed_plan(m, c, 50) for m, c in ((0.5, 1.0), (2.0, 2.0), (5.0, 10.0),
                                                 (10.0, 100.0))]
    allocate(plans, ["lammps"], 100.0)
    ran = [sp.state.mass_ratio for sp in plans if "lammps" in sp.scenes]
    assert ran == [0.5, 2.0, 5.0]
    assert "401 CPU s" in plans[3].skipped["lammps"]
    spent = sum(sp.predicted_cpu_s["lammps"] for sp in plans if "lammps" in sp.scenes)
    assert spent <= 100.0 and spent > 100.0 - 10.0  # the budget used to within a replica
    # water-filling: m0/m = 5 takes its smallest run (41 s, above the equal share of 33),
    # the other two split the 59 s left: 28 and 14 replicas (29 s each)
    assert [sp.scenes["lammps"].n_replicas for sp in plans[:3]] == [28, 14, 4]


def test_a_capped_plan_is_not_run_and_says_why():
    from granlmp.workflow.demo_impurity import allocate

    capped = _costed_plan(10.0, 1.0, 8)
    capped.plan.cost, capped.plan.predicted_cpu_s = {}, {}  # type: ignore[union-attr]
    capped.plan.notes = ["a diffusive window needs s_max = 480"]  # type: ignore[union-attr]
    plans = [_costed_plan(2.0, 1.0, 8), capped]
    allocate(plans, ["lammps"], 100.0)
    assert "lammps" in plans[0].scenes and "lammps" not in capped.scenes
    assert capped.skipped["lammps"] == "not run: a diffusive window needs s_max = 480"


def test_first_engine_spends_its_part_and_the_second_the_rest():
    from granlmp.workflow.demo_impurity import FIRST_ENGINE_SHARE, allocate

    # edmd plans 2 x (50 x 2 + 1) = 202 CPU s, above its part 0.6 x 200 = 120: both states
    # cut to (60 - 1)/2 = 29 replicas (59 s each, 118 in all); lammps gets the 82 left
    plans = [_costed_plan(m, 1.0, 50, edmd_per_replica_s=2.0) for m in (0.5, 2.0)]
    allocate(plans, ["edmd", "lammps"], 200.0)
    assert FIRST_ENGINE_SHARE == 0.6
    assert [sp.scenes["edmd"].n_replicas for sp in plans] == [29, 29]
    spent = {e: sum(sp.predicted_cpu_s[e] for sp in plans) for e in ("edmd", "lammps")}
    assert spent["edmd"] == pytest.approx(118.0)
    # lammps: 41 s each, 40 replicas (the 82 s left, analysis 1 s per state)
    assert [sp.scenes["lammps"].n_replicas for sp in plans] == [40, 40]
    assert spent["edmd"] + spent["lammps"] <= 200.0


# ------------------------------------------------------------- the quick study
@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo-impurity")
    assert main(["demo", "impurity", "--quick", "--out", str(out), "--json"]) == 0
    return out


def _results_rows(report: str) -> dict[tuple[str, str], list[str]]:
    """The report's 'Results per state' table: (state, engine) -> cells."""
    section = report.split("## Results per state")[1].split("##")[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) > 2 and cells[0].startswith("packing"):
            rows[(cells[0], cells[1])] = cells
    return rows


def _state_name(pt: dict) -> str:
    return (f"packing {pt['packing_fraction']:g}, sigma0/sigma {pt['size_ratio']:g}, "
            f"alpha {pt['alpha']:g}, m0/m {pt['mass_ratio']:g}")


def _num(cell: str) -> tuple[float, float]:
    v, e = re.match(r"([-\d.e+]+) ± ([-\d.e+]+)", cell).groups()
    return float(v), float(e)


@pytest.mark.slow
def test_quick_study_writes_report_figure_and_json(quick_study):
    report = (quick_study / "report.md").read_text()
    png = quick_study / rep.FIGURE
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size < 200_000
    assert f"]({rep.FIGURE})" in report
    data = json.loads((quick_study / "impurity.json").read_text())
    assert data["quick"] is True and len(data["states"]) == len(_results_rows(report)) // 2


@pytest.mark.slow
def test_quick_report_numbers_are_its_json(quick_study):
    report = (quick_study / "report.md").read_text()
    rows = _results_rows(report)
    data = json.loads((quick_study / "impurity.json").read_text())
    keys = data["theory_keys"]
    checked = 0
    for st in data["states"]:
        name = _state_name(st["point"])
        if st["refusal"]:
            # a refused state shows the refusal, not numbers
            assert all(rows[(name, e)][2] == "planner refused" for e in data["engines"])
            assert st["refusal"] in report
            continue
        for e, row in st["rows"].items():
            cells = rows[(name, e)]
            lim = ((row.get("hard_sphere_limit") or {}).get("limit") or {}).get(
                "D_einstein") or {}
            d = lim["value"] if lim.get("value") is not None else row["D_einstein"]
            d *= (row.get("tracer_limit") or {}).get("D_factor", 1.0)  # one impurity
            if not row["diffusive"]:
                assert cells[5] == "non_diffusive_window"
                continue
            conv = st["theory"][keys["converged"]]
            v, _ = _num(cells[5])
            assert v == pytest.approx(d, rel=5e-4)  # four significant digits
            r, _ = _num(cells[7])
            assert r == pytest.approx(d / conv, abs=5e-4)  # three decimals
            assert cells[4] == str(row["n_replicas"])
            checked += 1
    assert checked >= 2


#: the theory's known gap at packing 0.1, alpha = 0.9: correlated (ring) collisions make
#: the simulated D* larger than every kinetic-theory order, never smaller; measured
#: D*/D*(Eq. 5.1) = 1.099 +- 0.009 for self-diffusion (README, `granlmp demo`), the value
#: plus 5 of its sigma (as tests/test_readme.py)
GAP = 1.15
GAP_STATES = {"max_packing": 0.1, "min_alpha": 0.9}


@pytest.mark.slow
def test_quick_event_driven_values_within_statistics_of_the_theory(quick_study):
    # At the quick study's statistics (1 impurity, 10-20% on D0*, 5-8% on phi, one
    # sigma) the event-driven D0* lies between the lowest of the theory's three orders and
    # GAP times the highest, within 3 of its standard errors, and phi within 3 standard
    # errors of Eq. 3.18 (which neglects the impurity's own cumulant, a percent-level
    # effect).
    data = json.loads((quick_study / "impurity.json").read_text())
    keys = data["theory_keys"]
    checked = 0
    for st in data["states"]:
        row = st["rows"].get("edmd")
        if row is None or "error" in row or not row["diffusive"]:
            continue
        pt, th = st["point"], st["theory"]
        assert pt["packing_fraction"] <= GAP_STATES["max_packing"]
        assert pt["alpha"] >= GAP_STATES["min_alpha"]  # GAP is known here only
        orders = [th[keys[k]] for k in ("first_sonine", "second_sonine", "converged")
                  if th[keys[k]] is not None]
        d, err = row["D_einstein"], row["D_einstein_err"]
        assert min(orders) - 3 * err <= d <= GAP * max(orders) + 3 * err, (pt, d, err, orders)
        phi, perr = row["phi_measured"], row["phi_measured_err"]
        assert abs(phi - th[keys["phi"]]) <= 3 * perr, (pt, phi, perr)
        checked += 1
    assert checked >= 2
