"""granlmp.edmd.run: the Trajectory contract, determinism, checkpoint/resume, errors."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import granlmp.edmd.engine as engine
from granlmp import Scene, Trajectory
from granlmp.edmd import CollapseError, run

IMPURITY = {"n_particles": 300, "packing_fraction": 0.2, "cooling": "rescaled",
            "s_equilibrate": 1.0, "s_max": 3.0, "sample_interval": 0.25, "seed": 7,
            "tracers": {"kind": "impurity", "count": 3, "mass_ratio": 2.0, "size_ratio": 1.4}}


ARRAYS = ("s", "t", "T", "lnT_cooled", "collisions_per_particle", "pos", "vel")


def assert_identical(a, b):
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.monitors.keys() == b.monitors.keys()
    for k in a.monitors:
        np.testing.assert_array_equal(a.monitors[k], b.monitors[k], err_msg=k)
    assert a.meta["counters"] == b.meta["counters"]


def test_trajectory_contract(make_scene, tmp_path):
    sc = make_scene(IMPURITY)
    tr = run(sc)
    tr.save(tmp_path / "t.npz")
    back = Trajectory.load(tmp_path / "t.npz")
    assert_identical(tr, back)
    m = sc.n_samples
    assert tr.engine == "edmd" and tr.complete
    np.testing.assert_array_equal(tr.s, sc.s_grid)
    assert tr.pos.shape == (m, 3, 3) and tr.vel.shape == (m, 3, 3)
    assert np.all(np.diff(tr.t) > 0)
    assert np.all(np.diff(tr.collisions_per_particle) > 0)
    assert tr.collisions_per_particle[0] == pytest.approx(0, abs=0.05)
    assert np.all(np.abs(tr.T - 1) < 0.1)  # rescaled
    assert np.all(np.diff(tr.lnT_cooled) < 0)  # cooling, in both modes
    assert set(tr.monitors) == {"transverse_ratio", "structure_factor_kmin"}
    assert np.all(np.isfinite(tr.monitors["transverse_ratio"]))
    meta = tr.meta
    assert meta["code_version"] and meta["wall_s"] > 0 and meta["cpu_s"] > 0
    for key in ("collisions", "tc_elastic", "cell_crossings"):
        assert key in meta["counters"]
    assert meta["bytes_per_particle"] < 400
    # Unwrapped tracer positions move continuously (no jumps of a box length).
    step = np.abs(np.diff(tr.pos, axis=0)).max()
    assert step < 0.5 * sc.box_length
    # Self tracers, free cooling, no monitors.
    sc2 = make_scene(IMPURITY, cooling="free", tracers=dict(kind="self", count=5),
                     observables=["msd"])
    tr2 = run(sc2)
    assert tr2.pos.shape == (sc2.n_samples, 5, 3) and tr2.monitors == {}
    assert tr2.vel is None  # "vacf" not observed: no velocities sampled
    assert tr2.T[-1] < tr2.T[0]
    np.testing.assert_allclose(tr2.lnT_cooled, np.log(tr2.T))


@pytest.mark.parametrize("dim", [2, 3])
def test_monitors_match_definition(make_scene, dim):
    """transverse_ratio = sum_a sum_{b != a} |sum_j m_j v_jb e^{i k x_ja}|^2 /
    ((d-1) sum_j m_j^2 |v_j|^2) and S(k_min) = (1/N) mean_a |sum_j e^{i k x_ja}|^2,
    k = 2 pi / L, recomputed here from the engine's positions and velocities."""
    from granlmp.edmd import build_system

    sc = make_scene(IMPURITY, dim=dim, n_particles=400)
    s = build_system(sc)
    s.advance_collisions(2000)
    assert s.advance_to_s(s.s + 0.3)
    mon = s.monitors()
    x = s.positions(at_sample=True)
    v = s.velocities()
    m = np.ones(sc.n_total)
    m[sc.n_particles:] = sc.mass_ratio
    e = np.exp(2j * np.pi * x / sc.box_length)  # (N, d), axis a
    num = sum(abs((m * v[:, b] * e[:, a]).sum()) ** 2
              for a in range(dim) for b in range(dim) if b != a)
    ratio = num / ((dim - 1) * (m**2 * (v**2).sum(1)).sum())
    sk = np.mean([abs(e[:, a].sum()) ** 2 for a in range(dim)]) / sc.n_total
    assert mon["transverse_ratio"] == pytest.approx(ratio, rel=1e-9)
    assert mon["structure_factor_kmin"] == pytest.approx(sk, rel=1e-9)
    assert 0.0 < ratio < 20 and 0.0 < sk < 20


def test_sample_into_writes_what_the_getters_return(make_scene):
    """One call writes row k of the tracer buffers and element k of the monitor buffers,
    bit for bit what tracer_positions, tracer_velocities and monitors return; a buffer it
    cannot write in place is refused with its name."""
    from granlmp.edmd import build_system

    sc = make_scene(IMPURITY)
    s = build_system(sc)
    s.advance_collisions(1000)
    assert s.advance_to_s(s.s + 0.2)
    idx = np.arange(sc.n_particles, sc.n_total, dtype=np.int32)
    m, d = len(idx), sc.dim
    pos, vel, tr, sk = np.zeros((3, m, d)), np.zeros((3, m, d)), np.zeros(3), np.zeros(3)
    s.sample_into(1, idx, pos, vel, tr, sk)
    mon = s.monitors()
    assert pos[1].tobytes() == s.tracer_positions(idx).tobytes()
    assert vel[1].tobytes() == s.tracer_velocities(idx).tobytes()
    assert (tr[1], sk[1]) == (mon["transverse_ratio"], mon["structure_factor_kmin"])
    assert not pos[[0, 2]].any() and not vel[[0, 2]].any() and tr[0] == sk[2] == 0.0
    s.sample_into(2, idx, None, vel, None, None)  # None: not sampled
    assert vel[2].tobytes() == vel[1].tobytes() and not pos[2].any() and tr[2] == 0.0
    bad = {"pos": np.zeros((3, m, d), dtype=np.float32),            # would be a copy
           "vel": np.zeros((3, d, m)).transpose(0, 2, 1),             # not C-contiguous
           "transverse": np.zeros((3, 2))}                            # wrong shape
    for name, buf in bad.items():
        args = {"pos": None, "vel": None, "transverse": None, "sk": None, name: buf}
        with pytest.raises(ValueError, match=name):
            s.sample_into(0, idx, **args)
    with pytest.raises(ValueError, match="sk: sample out of range"):
        s.sample_into(3, idx, None, None, None, sk)


def test_same_seed_bit_identical_and_replicas_differ(make_scene, monkeypatch):
    sc = make_scene(IMPURITY)
    a, b = run(sc), run(sc)
    assert_identical(a, b)
    # Where Python cuts the event loop into chunks never changes the dynamics.
    monkeypatch.setattr(engine, "CHUNK_EVENTS", 97)
    assert_identical(a, run(sc))
    c = run(sc, replica=1)
    assert not np.array_equal(a.pos, c.pos)


@pytest.mark.parametrize("phase", ["melt", "equil", "sample"])
def test_checkpoint_resume_bit_identical(make_scene, tmp_path, monkeypatch, phase):
    """Interrupt during melting, equilibration or sampling; the resumed run is identical."""
    sc = make_scene(IMPURITY, edmd=dict(checkpoint_interval=0.5))
    monkeypatch.setattr(engine, "CHUNK_EVENTS", 500)
    ref = run(sc)
    path = tmp_path / "ck.npz"
    calls = {"n": 0}

    def hook(runner):
        if runner.prog["phase"] == phase:
            calls["n"] += 1
            if calls["n"] == 2:
                raise KeyboardInterrupt

    monkeypatch.setattr(engine, "_chunk_hook", hook)
    with pytest.raises(KeyboardInterrupt):
        run(sc, checkpoint=path)
    assert path.exists()
    monkeypatch.setattr(engine, "_chunk_hook", None)
    res = run(sc, checkpoint=str(path))
    assert_identical(ref, res)
    # A finished checkpoint returns the same result again.
    again = run(sc, checkpoint=path)
    assert_identical(ref, again)
    # A checkpoint of another scene or replica is refused.
    with pytest.raises(ValueError, match="another scene"):
        run(sc, replica=3, checkpoint=path)


def test_granlmp_run_writes_no_checkpoint_of_a_finished_replica(make_scene, tmp_path,
                                                                  monkeypatch):
    """run_scene writes the trajectory at once, so the engine skips its checkpoint of the
    finished state (the same samples); periodic and Ctrl-C checkpoints stay, and a run
    interrupted in its samples resumes from them bit-identically."""
    from granlmp.workflow.run import run_scene, trajectory_path

    sc = make_scene(IMPURITY, edmd=dict(checkpoint_interval=0.5))
    monkeypatch.setattr(engine, "CHUNK_EVENTS", 500)
    ref = run(sc)
    saved: list[str] = []
    save = engine._Runner.save

    def counted(runner):
        saved.append(runner.prog["phase"])
        save(runner)

    monkeypatch.setattr(engine._Runner, "save", counted)

    def hook(runner):
        if runner.prog["phase"] == "sample" and runner.prog["k"] == 4:
            raise KeyboardInterrupt

    monkeypatch.setattr(engine, "_chunk_hook", hook)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_scene(sc, "edmd", out, progress=False, keep_trajectories=True)
    assert (out / "checkpoint_edmd_r0").exists() and saved[-1] == "sample"
    monkeypatch.setattr(engine, "_chunk_hook", None)
    run_scene(sc, "edmd", out, progress=False, keep_trajectories=True)
    assert "done" not in saved and "sample" in saved
    assert not (out / "checkpoint_edmd_r0").exists()
    assert_identical(ref, Trajectory.load(trajectory_path(out, "edmd", 0)))
    # the engine's own call still checkpoints the finished state (it returns it again)
    run(sc, checkpoint=tmp_path / "ck.npz")
    assert saved[-1] == "done" and (tmp_path / "ck.npz").exists()


def test_bad_arguments(make_scene, tmp_path):
    sc = make_scene(IMPURITY)
    with pytest.raises(TypeError):
        run("scene.toml")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        run(sc, replica=-1)
    with pytest.raises(TypeError):
        run(sc, replica=1.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        run(sc, progress="yes")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="directory"):
        run(sc, checkpoint=tmp_path)
    bad = tmp_path / "junk.npz"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a readable"):
        run(sc, checkpoint=bad)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.alpha = 1.5  # a Scene cannot change after validation
    with pytest.raises(ValueError, match="alpha"):
        dataclasses.replace(sc, alpha=1.5)  # a changed copy is validated again


def test_inelastic_collapse_raises_not_hangs():
    """Strong dissipation without the TC guard collapses; a clear error, quickly."""
    sc = Scene.from_dict(dict(dim=2, n_particles=400, packing_fraction=0.6, alpha=0.05,
                              cooling="rescaled", s_equilibrate=50.0, s_max=1.0,
                              sample_interval=0.5, tracers=dict(kind="self", count=1),
                              edmd=dict(tc_model=0.0, melt_collisions=1.0)), warn=False)
    with pytest.raises(CollapseError, match="inelastic collapse"):
        run(sc)


def test_tc_model_counts_elastic_collisions(make_scene):
    sc = make_scene(IMPURITY, dim=2, n_particles=400, packing_fraction=0.6, alpha=0.3,
               tracers=dict(kind="self", count=1), s_equilibrate=0.5, s_max=1.0,
               edmd=dict(tc_model=0.05), observables=["msd"])
    tr = run(sc)
    assert tr.meta["counters"]["tc_elastic"] > 0
    assert math.isfinite(tr.lnT_cooled[-1])
