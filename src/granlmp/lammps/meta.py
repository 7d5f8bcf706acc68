"""The metadata a LAMMPS run records: timings, counters, overlap and collision methods."""

from __future__ import annotations

import math
import time
from typing import Any

from .checkpoint import RunState
from .inputs import Design
from .parallel import World


def finish_meta(state: RunState, wall0: float, cpu0: float, ds: Design,
                world: World | None) -> dict[str, Any]:
    """Timings (this run plus the segments before a resume), counters and the overlap and
    collision-count records. With ``world`` also the CPU time of all ranks (collective)."""
    wall = time.perf_counter() - wall0 + state.wall_prev
    cpu = time.process_time() - cpu0 + state.cpu_prev
    fext = state.max_fext
    loop = state.loop_wall
    out = {
        "wall_s": wall, "cpu_s": cpu,
        "counters": state.counters(),
        "steps_per_s": state.steps / wall if wall > 0 else float("nan"),
        # time inside LAMMPS 'run' commands only (no setup, gathers, sampling)
        "loop_wall_s": loop, "loop_cpu_s": state.loop_cpu,
        "loop_steps_per_s": state.steps / loop if loop > 0 else float("nan"),
        "steps_equilibrate": state.step_zero,
        "t_equilibrate": state.t_zero,
        "max_force_component": fext,
        "max_overlap": fext / ds.kn_min,
        "max_overlap_fraction": fext / ds.kn_min / ds.sigma_min,
        "max_overlap_method": ("largest |F_a| (fix ave/histo of fx fy fz every nevery steps) / "
                               "k_n of the softest pair. For one contact along an axis an upper "
                               "bound: the damping force adds to k_n xi before the peak "
                               "(max F / k_n xi_max = 1.002, 1.026, 1.10 at alpha = 0.9, "
                               "0.7, 0.5); up to sqrt(d) low for a contact off the axes"),
        "collisions_method": ("contact counting: compute contact/atom every ncontact steps, "
                              "collisions = integral of contacts dt / tc_discrete (the "
                              "phase-averaged duration of a Verlet contact of the "
                              "fluid-fluid pair, used for all pairs)"),
        "temperature_definition": "T = sum_fluid m v^2/(d N_fluid) (no momentum dof removed)",
        "collisions_per_s_enskog": ds.omega_e / (math.sqrt(2.0) / ds.ell),
        "checkpoints_written": state.checkpoints,
    }
    if world is not None:  # collective: only on the successful path
        out["cpu_s_all_ranks"] = world.sum(time.process_time() - cpu0) + state.cpu_all_prev
        out["loop_cpu_s_all_ranks"] = world.sum(state.loop_cpu)
    return out
