"""The error budget in results.json, the text report and the sweep table."""

import json

from granlmp.analysis import DiffusionAnalysis, ornstein_uhlenbeck_trajectory
from granlmp.io import strict_json
from granlmp.scene import Scene
from granlmp.workflow.report import budget_summary, budget_text, result_rows, window_text
from granlmp.workflow.summary import RESULT_KEYS, summarize
from granlmp.workflow.sweep_report import sweep_table

KEYS = ("statistical", "statistical_uncertainty", "fit_window", "finite_size",
        "concentration", "softness", "total", "dominant")


def _result(s_max=60.0):
    sc = Scene.from_dict(dict(dim=3, n_particles=500, packing_fraction=0.1, alpha=0.9,
                              s_max=s_max, sample_interval=0.2,
                              tracers=dict(kind="self", count=64)), warn=False)
    trs = [ornstein_uhlenbeck_trajectory(sc, omega=1.0, seed=k) for k in range(4)]
    return summarize(trs, "edmd", DiffusionAnalysis(trs).run())


def test_results_json_carries_budgets_and_one_flags_list():
    res = json.loads(strict_json(_result()))
    assert {"error_budget", "flags"} <= set(RESULT_KEYS)
    for name in ("error_budget", "error_budget_green_kubo"):
        b = res[name]
        assert all(k in b for k in KEYS)
        assert 0 < b["finite_size"] < 0.05  # the box term of a 3D box (theory.finite_size)
        assert b["concentration"] is None and b["softness"] is None
        assert b["dominant"] in ("statistical", "fit_window")
    assert res["flags"] == [] and res["zeta_reference"] is None
    short = _result(s_max=6.0)          # the window cannot start past 5/omega1
    assert "non_diffusive_window" in short["flags"]


def test_report_rows_and_sweep_table_show_the_budget():
    res = _result()
    rows = dict(result_rows(res))
    line = rows["D* Einstein error budget"]
    assert line.startswith("total ") and f"({res['error_budget']['dominant']})" in line
    assert f"finite_size {100 * res['error_budget']['finite_size']:.2g}%" in line
    assert "softness -" in line
    assert "bar ±41%" in line                       # 4 replicas: 1/sqrt(6)
    assert rows["fit window"].startswith("s = ") and "collisions per particle" in rows[
        "fit window"]
    assert rows["flags (do not quote)"] == "-"
    table = sweep_table([{"point": {"alpha": 0.9}, "engine": "edmd", **res}])
    header, _, row = table.splitlines()
    assert "D_E budget" in header and "flags" in header
    assert budget_summary(res["error_budget"]) in row
    assert header.count("|") == row.count("|")
    assert budget_text(None) == "-" and window_text(None) == "-"
