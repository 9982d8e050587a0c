"""Stacking precision in the work cell: where a block put on a stack lands.

    .venv/bin/python benchmarks/stacking.py [--trials 50] [--seed 0]

* One scripted demonstration (red block D → A in the paper's cell) teaches the motion
  (keyframes), as in benchmarks/execution.py.
* Each trial: a random layout of 3–6 zones; on one zone a stack of two blocks, each set off
  the centre of what it stands on by up to 12 mm (the base from the zone, the second from the
  base) and turned by up to 25°, as people leave them; a third block on another zone.
  1. zone to zone: the third block is moved onto an empty zone (the reference figure);
  2. onto the stack, aimed at the top face the camera sees (what the skill does);
  3. the same trial reset and the same move aimed at the zone's centre (what it did before),
     side by side in the same run.
* The error of a move is the horizontal distance between the block's centre and the centre of
  what it was put on (the zone's centre, or the block below), both from the simulator's true
  poses, by this script, not from the perceiver. A block that does not end up resting on what
  it was put on is a failed stacking.

Results go to docs/benchmarks.md, between `<!-- stacking:start -->` and `<!-- stacking:end -->`.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from demoplan.execution.cell import CellWorld
from demoplan.perception.perceivers import CameraPerceiver
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import Block, Scene, load_scene
from demoplan.skills import MoveSkill, perform_move

sys.path.insert(0, str(Path(__file__).resolve().parent))
from perception import random_layout
from report import cpu, write_section

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- stacking:start -->", "<!-- stacking:end -->"
#: How far (m) a block of the stack is set off the centre of what it stands on, at most.
OFFSET = 0.012
YAW = 25.0
#: Vertical tolerance (m) for "resting on what it was put on".
RESTING = 0.006


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    paper = load_scene()
    with CellWorld(paper) as world:
        world.arrange(paper)
        skill = world.demonstrate("red_block", "A").skill
    assert skill is not None
    zone_errors: list[float] = []
    aimed: dict[str, list[float]] = {"top face": [], "zone centre": []}
    failed: dict[str, int] = {"zone": 0, "top face": 0, "zone centre": 0}
    started = time.perf_counter()
    for trial in range(args.trials):
        scene, stack_zone, free_zone = trial_scene(rng, paper)
        this: dict[str, float | None] = {}
        with SimulatedCell(scene) as cell:  # a cell per layout
            this["zone"] = move(cell, skill, scene, "green_block", free_zone, "the zone")
            for aim in aimed:
                cell.reset(scene)
                this[aim] = move(cell, skill, scene, "green_block", stack_zone, aim)
        for kind, error in this.items():
            if error is None:
                failed[kind] += 1
            else:
                (zone_errors if kind == "zone" else aimed[kind]).append(error)
        said = ", ".join(
            f"{kind} {'failed' if e is None else f'{e * 1000:.1f} mm'}" for kind, e in this.items()
        )
        print(f"trial {trial + 1}/{args.trials}: {said}", flush=True)
    wall = time.perf_counter() - started
    section = markdown(args, zone_errors, aimed, failed, wall)
    write_section(args.output, section, START, END)
    print(section)
    # The "before" row may fail (a block pushed off the stack): it is there to compare with.
    ok = within(aimed["top face"], zone_errors) and not failed["zone"] and not failed["top face"]
    return 0 if ok else 1


def within(stacked: list[float], zone: list[float]) -> bool:
    """The target: stacked no worse than zone to zone (half a millimetre is measuring noise)."""
    return bool(stacked and zone) and statistics.median(stacked) <= statistics.median(zone) + 5e-4


def trial_scene(rng: np.random.Generator, paper: Scene) -> tuple[Scene, str, str]:
    """A layout with a two-block stack on one zone and a green block on another."""
    layout = random_layout(rng, paper.cameras, paper.table)
    stack_zone, start_zone, free_zone = (
        layout.zones[int(i)].name for i in rng.choice(len(layout.zones), 3, replace=False)
    )

    def off() -> tuple[float, float]:
        x, y = rng.uniform(-OFFSET, OFFSET, 2)
        return round(float(x), 4), round(float(y), 4)

    blocks = (
        Block("red", zone=stack_zone, offset=off(), yaw=float(rng.uniform(-YAW, YAW))),
        Block("blue", on="red_block", offset=off(), yaw=float(rng.uniform(-YAW, YAW))),
        Block("green", zone=start_zone),
    )
    return replace(layout, blocks=blocks), stack_zone, free_zone


def move(
    cell: SimulatedCell, skill: MoveSkill, scene: Scene, block: str, zone: str, aim: str
) -> float | None:
    """Move `block` onto `zone` (onto what stands there); the error against the truth, or None
    when the block does not rest on what it was put on."""
    seen = CameraPerceiver(cell.camera(scene.perception_camera), scene).observations_by_name()
    target = scene.zone(zone)
    truth = cell.block_poses()
    below = next(
        (n for n, (p, _) in truth.items() if n != block and target.contains(p[0], p[1])
         and all(not target.contains(q[0], q[1]) or q[2] <= p[2] for q, _ in truth.values())),
        None,
    )  # fmt: skip
    others = [o for name, o in seen.items() if name != block]
    if aim == "zone centre":  # as before: the stack's top taken to be at the zone's centre
        others = [replace(o, x=target.x, y=target.y) if target.contains(o.x, o.y) else o
                  for o in others]  # fmt: skip
    outcome = perform_move(
        cell, skill, seen[block], target, scene.table.height, [seen[block], *others]
    )
    cell.advance(0.3)
    if not outcome.ok:
        return None
    truth = cell.block_poses()
    placed = truth[block][0]
    size = next(b.size for b in scene.blocks if b.name == block)
    if below is None:
        centre, floor = np.array([target.x, target.y]), scene.table.height
    else:
        centre, floor = truth[below][0][:2], truth[below][0][2] + size / 2
    if abs(placed[2] - size / 2 - floor) > RESTING:
        return None
    return float(np.hypot(*(placed[:2] - centre)))


def stats(values: list[float]) -> str:
    if not values:
        return "—"
    ordered = sorted(values)
    p95 = ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))]
    return (
        f"{statistics.median(values) * 1000:.1f} mm / {p95 * 1000:.1f} mm / "
        f"{max(values) * 1000:.1f} mm"
    )


def markdown(
    args: argparse.Namespace,
    zone: list[float],
    aimed: dict[str, list[float]],
    failed: dict[str, int],
    wall: float,
) -> str:
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    top, centre = aimed["top face"], aimed["zone centre"]
    ratio = statistics.median(top) / statistics.median(zone) if top and zone else float("nan")
    verdict = "PASS" if within(top, zone) else "FAIL"
    lines = [
        START,
        "## Stacking precision",
        "",
        f"- Date (UTC): {now}",
        f"- Command: `python benchmarks/stacking.py --trials {args.trials} --seed {args.seed}`",
        f"- Machine: {platform.platform()}; {cpu()}; Python {platform.python_version()}",
        f"- Trials: {args.trials} random layouts (3–6 zones), a two-block stack set off by up to "
        f"{OFFSET * 1000:.0f} mm per level and turned by up to {YAW:.0f}°; wall time {wall:.0f} s",
        "",
        "| move | error median / p95 / worst | failed |",
        "|---|---:|---:|",
        f"| zone to an empty zone (reference) | {stats(zone)} | {failed['zone']} |",
        f"| onto a 2-high stack, aimed at the top face seen (now) | {stats(top)} | "
        f"{failed['top face']} |",
        f"| onto a 2-high stack, aimed at the zone's centre (before) | {stats(centre)} | "
        f"{failed['zone centre']} |",
        "",
        f"Ratio of medians, stacked (top face) to zone to zone: {ratio:.2f}. Target: the 3-high "
        f"stack's error within the zone-to-zone figure: **{verdict}**.",
        "",
        "Method: the error is the horizontal distance between the placed block's centre and the "
        "centre of what it was put on, from the simulator's true poses (this script's own "
        "arithmetic, not the perceiver's). The skill aims with the camera's observations; the "
        "'before' row replaces the stack's observed centre by the zone's centre, which is where "
        "the skill used to aim (both rows carry the block at today's height: clear of the "
        "stack by 5 cm). A move failed when the arm reported a failure or the block did not "
        "end up resting on what it was put on.",
        END,
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
