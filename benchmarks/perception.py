"""Camera perception against the simulator's truth, and the simulation's speed.

    .venv/bin/python benchmarks/perception.py [--scenes 500] [--layouts 5] [--moves 6]

* Randomised scenes: several zone layouts (3–6 zones each), and per layout scenes of 1–6 blocks
  of distinct colours (6 in the palette), on random zones, some stacked up to three high.
  Each scene is perceived from the camera (RGB + depth, 320×240) and from the simulator's block
  poses; accuracy is over every candidate ground atom of the vocabulary (at, on, empty, clear,
  held, colour) for the scene's objects.
* Time per frame: rendering (RGB and depth) and image processing, medians.
* Real-time factor with IK and control running: scripted pick-and-place moves.

Results go to docs/benchmarks.md, between `<!-- perception:start -->` and `<!-- perception:end -->`.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from demoplan.perception import PosePerceiver, scene_objects, to_percept
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import COLOURS, Block, Camera, Scene, Table, Zone, load_scene
from demoplan.scene.model import REACHABLE_X, REACHABLE_Y, reachable
from demoplan.world import cell_vocabulary

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- perception:start -->", "<!-- perception:end -->"


def random_layout(rng: np.random.Generator, cameras: tuple[Camera, ...], table: Table) -> Scene:
    """3–6 zones at random reachable places, at least 14 cm apart (centre to centre)."""
    count = int(rng.integers(3, 7))
    zones: list[Zone] = []
    names = "ABCDEFGH"
    while len(zones) < count:
        x = rng.uniform(REACHABLE_X[0] + 0.03, REACHABLE_X[1] - 0.03)
        y = rng.uniform(REACHABLE_Y[0] + 0.05, REACHABLE_Y[1] - 0.05)
        if not reachable(x, y) or not table.contains(x, y, 0.05):
            continue
        if all(np.hypot(x - z.x, y - z.y) >= 0.14 for z in zones):
            zones.append(Zone(names[len(zones)], round(x, 3), round(y, 3)))
    return Scene(zones=tuple(zones), table=table, cameras=cameras)


def random_blocks(rng: np.random.Generator, layout: Scene) -> tuple[Block, ...]:
    count = int(rng.integers(1, 7))
    colours = list(rng.permutation(list(COLOURS))[:count])
    blocks: list[Block] = []
    free_zones = [z.name for z in layout.zones]
    rng.shuffle(free_zones)
    heights: dict[str, int] = {}
    for colour in colours:
        tops = [
            b for b in blocks if not any(o.on == b.name for o in blocks) and heights[b.name] < 3
        ]
        yaw = float(rng.uniform(-45, 45))
        if free_zones and (not tops or rng.random() > 0.35):
            # Placed by hand: up to 2 cm off the zone's centre, turned at random.
            offset = (float(rng.uniform(-0.02, 0.02)), float(rng.uniform(-0.02, 0.02)))
            blocks.append(Block(str(colour), zone=free_zones.pop(), offset=offset, yaw=yaw))
            heights[f"{colour}_block"] = 1
        elif tops:
            below = tops[int(rng.integers(len(tops)))]
            offset = (float(rng.uniform(-0.008, 0.008)), float(rng.uniform(-0.008, 0.008)))
            blocks.append(Block(str(colour), on=below.name, offset=offset, yaw=yaw))
            heights[f"{colour}_block"] = heights[below.name] + 1
    return tuple(blocks)


def candidate_atoms(scene: Scene) -> int:
    objects = scene_objects(scene)
    return len(list(cell_vocabulary().atoms_over(objects)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=500)
    parser.add_argument("--layouts", type=int, default=5)
    parser.add_argument("--moves", type=int, default=6, help="pick-and-place moves for the RTF")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    paper = load_scene()
    per_layout = [args.scenes // args.layouts] * args.layouts
    per_layout[-1] += args.scenes - sum(per_layout)

    atoms_total = atoms_wrong = exact = scenes = 0
    renders: list[float] = []
    processing: list[float] = []
    failures: list[str] = []
    for index, count in enumerate(per_layout):
        layout = random_layout(rng, paper.cameras, paper.table)
        with SimulatedCell(layout) as cell:
            truth = PosePerceiver(cell)
            for _ in range(count):
                scene = layout.with_blocks(*random_blocks(rng, layout))
                cell.reset(scene)
                camera = cell.camera_perceiver()
                started = time.perf_counter()
                frame = cell.frame(scene.perception_camera)
                rendered = time.perf_counter()
                seen = to_percept(camera.read(frame), scene).state
                processed = time.perf_counter()
                renders.append(rendered - started)
                processing.append(processed - rendered)
                expected = truth.percept().state
                wrong = len(seen ^ expected)
                atoms_total += candidate_atoms(scene)
                atoms_wrong += wrong
                exact += wrong == 0
                scenes += 1
                if wrong and len(failures) < 10:
                    failures.append(
                        f"layout {index}, blocks {[(b.name, b.zone or b.on) for b in scene.blocks]}: "
                        f"missed {sorted(map(str, expected - seen))}, extra {sorted(map(str, seen - expected))}"
                    )
        print(f"layout {index}: {count} scenes, {atoms_wrong} wrong atoms so far", flush=True)

    rtf, physics, ik = real_time_factor(paper, args.moves)
    accuracy = 1 - atoms_wrong / atoms_total
    render_ms = statistics.median(renders) * 1000
    process_ms = statistics.median(processing) * 1000
    frame_ms = statistics.median(np.add(renders, processing)) * 1000
    lines = [
        START,
        "## Perception and simulation",
        "",
        f"- Date (UTC): {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
        f"- Command: `{' '.join([Path(sys.executable).name, *sys.argv])}`",
        f"- Machine: {platform.platform()}; {cpu()}; Python {platform.python_version()}",
        f"- Scenes: {scenes} over {args.layouts} random zone layouts (3–6 zones), 1–6 blocks of "
        f"distinct colours among {len(COLOURS)}, some stacked up to three high, each placed up to "
        f"2 cm off its zone's centre (8 mm off the block below) and turned up to ±45°; "
        f"seed {args.seed}",
        "",
        "| measure | result | target |",
        "|---|---:|---:|",
        f"| predicate accuracy, camera vs simulator ({atoms_total} candidate atoms) | "
        f"{accuracy * 100:.3f} % ({atoms_wrong} wrong) | ≥ 99.9 % |",
        f"| scenes perceived exactly | {exact}/{scenes} | |",
        f"| ms per frame at 320×240: render RGB + depth (median) | {render_ms:.1f} | |",
        f"| ms per frame: image processing (median) | {process_ms:.1f} | |",
        f"| ms per frame: render + processing (median) | {frame_ms:.1f} | ≤ 30 |",
        f"| real-time factor, IK + control + physics ({args.moves} pick-and-place moves) | "
        f"{rtf:.1f}× | ≥ 20× |",
        f"| of its wall time: physics / IK | {physics:.0%} / {ik:.0%} | |",
        "",
        f"Verdicts: accuracy **{'PASS' if accuracy >= 0.999 else 'FAIL'}**, frame time "
        f"**{'PASS' if frame_ms <= 30 else 'FAIL'}**, real-time factor "
        f"**{'PASS' if rtf >= 20 else 'FAIL'}**.",
        "",
        "Method: each scene is set directly in the simulator (blocks placed on zones or on "
        "each other, then 0.2 s of physics to settle; arm parked), rendered once from the perception camera (MuJoCo offscreen, "
        "EGL on the CPU, shadows and multisampling off), and read by the camera perceiver; the "
        "pose perceiver gives the truth from the same simulator state. An atom is wrong when it "
        "is in one state and not the other. Rendering is timed around MuJoCo's RGB and depth "
        "passes; processing around back-projection, OpenCV segmentation and the state.",
    ]
    if failures:
        lines += ["", "Scenes perceived wrongly (first ones):", ""]
        lines += [f"- {f}" for f in failures]
    lines.append(END)
    write_section(args.output, "\n".join(lines))
    print("\n".join(lines))
    return 0


def real_time_factor(scene: Scene, moves: int) -> tuple[float, float, float]:
    with SimulatedCell(scene) as cell:
        cell.timing.physics = cell.timing.ik = 0.0
        zones = [scene.zone("A"), scene.zone("D")]
        started_sim, started = cell.time, time.perf_counter()
        for i in range(moves):
            block = "red_block"
            target = zones[i % 2]
            top = cell.block_poses()[block][0] + [0, 0, 0.0225]
            cell.move_ee(top + [0, 0, 0.12], 0.3)
            cell.move_ee(top + [0, 0, 0.002], 0.08)
            cell.set_suction(True)
            cell.move_ee(top + [0, 0, 0.12], 0.15)
            offset = cell.block_poses()[block][0] - cell.ee_pose().position
            goal = np.array([target.x, target.y, scene.table.height + 0.0245]) - offset
            cell.move_ee(goal + [0, 0, 0.12], 0.3)
            cell.move_ee(goal, 0.08)
            cell.set_suction(False)
            cell.advance(0.2)
            cell.move_ee(goal + [0, 0, 0.12], 0.2)
        wall = time.perf_counter() - started
        simulated = cell.time - started_sim
        return simulated / wall, cell.timing.physics / wall, cell.timing.ik / wall


def cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"CPU: {line.split(':', 1)[1].strip()}"
    except OSError:
        pass
    return f"CPU: {platform.processor() or 'unknown'}"


def write_section(path: Path, section: str, start: str = START, end: str = END) -> None:
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    if start in text and end in text:
        before, rest = text.split(start, 1)
        after = rest.split(end, 1)[1]
        text = before + section + after
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text(text)
    tmp.replace(path)


if __name__ == "__main__":
    sys.exit(main())
