"""The benchmark scripts keep their documented interface (bench_edmd.py --json)."""

import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_bench_edmd_json_one_scene():
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_edmd.py"), "--dim", "3",
                        "--n", "1000", "--phi", "0.3", "--alpha", "0.9", "--collisions", "20000",
                        "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines() if line.strip()]
    assert len(rows) == 1
    row = rows[0]
    for key in ("dim", "n", "phi", "alpha", "collisions", "cpu_s", "collisions_per_cpu_s",
                "bytes_per_particle"):
        assert key in row, key
    assert (row["dim"], row["n"], row["phi"], row["alpha"]) == (3, 1000, 0.3, 0.9)
    assert row["collisions"] >= 20000 and row["cpu_s"] > 0
    assert row["collisions_per_cpu_s"] == row["collisions"] / row["cpu_s"]
    assert 0 < row["bytes_per_particle"] < 400


def test_bench_edmd_rejects_bad_scene():
    for phi, msg in (("0.7", "--phi must be in"), ("0.6", "beyond freezing for --dim 3")):
        r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_edmd.py"), "--dim",
                            "3", "--n", "1000", "--phi", phi, "--json"], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 2 and msg in r.stderr and "Traceback" not in r.stderr, r.stderr
