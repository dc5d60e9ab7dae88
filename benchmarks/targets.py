"""The performance targets (issue "performance with the new physics") and the condition
they are measured in: every mechanism switch of ``[mechanisms]`` on.

The benchmarks print each as ``TARGET name value <= limit``; ``run_all.py`` gathers them
into one table, met or not (``make bench``).
"""

from __future__ import annotations

import contextlib
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: name -> upper limit
TARGETS = {
    # a 600 s Case 3 WT realisation against SUMO alone on the same demand and seed
    "cpu_ratio_to_sumo": 1.5,  # CPU time, the larger of the threaded and in-line runs'
    "wall_ratio_to_sumo_threaded": 1.2,  # SUMO in its own thread
    "wall_ratio_to_sumo_inline": 1.6,  # SUMO in line (each run of a study)
    # the T and WT of that realisation on one SUMO session (in line), CPU against SUMO alone's
    "pair_cpu_ratio_to_sumo": 2.0,
    # the best straight line of solver cost against vehicles present, 20-200 present [%]
    "per_vehicle_cost_line_deviation_pct": 10.0,
    # peak memory of a realisation from 600 to 3600 s simulated ("flat") [%]
    "memory_growth_600_to_3600_s_pct": 5.0,
    # the default study (3 cases x W, T, WT x 6 x 600 s) on 2 workers [min]
    "default_study_min_2_workers": 3.5,
    # every attribution step of the default study (make attribution) on 2 workers [min]
    "attribution_min_2_workers": 12.0,
    # compiling the kernels on a first run [s]
    "first_run_compile_s": 45.0,
}


def study_size_arguments(ap) -> None:
    """The default study's size as options of a benchmark's parser: ``--workers`` (2),
    ``--realisations`` (6) and ``--duration`` (600 s recorded)."""
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--realisations", type=int, default=6)
    ap.add_argument("--duration", type=float, default=600.0)


def every_mechanism() -> dict:
    """``[mechanisms]`` overrides that switch every mechanism on (each boolean key true)."""
    from bridgesim.config import MechanismsConfig

    return {name: True for name, field in MechanismsConfig.model_fields.items() if field.annotation is bool}


def target_line(name: str, value: float) -> str:
    """The line ``run_all.py`` reads: ``TARGET name value <= limit``."""
    return f"TARGET {name} {value:.2f} <= {TARGETS[name]:g}"


@contextlib.contextmanager
def revision_trees(revisions: list[str], folder: Path):
    """Temporary git worktrees of ``revisions`` (oldest first) in ``folder``, then this
    tree: a dict name -> root, in that order, the worktrees removed afterwards (how the
    ``--against`` benchmarks compare revisions in one invocation)."""
    trees = {}
    try:
        for k, rev in enumerate(revisions):
            trees[rev] = Path(folder) / f"rev{k}"
            git = ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(trees[rev]), rev]
            subprocess.run(git, check=True)
        trees["this tree"] = ROOT
        yield trees
    finally:
        for code, tree in trees.items():
            if code != "this tree":
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
