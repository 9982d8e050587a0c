"""The Baxter robot model, taken from the robosuite 1.5.2 wheel (MIT licence).

Only the wheel is downloaded (`pip download --no-deps`, so none of robosuite's dependencies), its
checksum checked, and the Baxter MJCF with the meshes it references (~29 MB) extracted into a
cache folder. robosuite itself is never installed.

    python -m demoplan.robots.assets      # fetch once; `make` does this
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from demoplan.errors import DemoplanError

WHEEL = "robosuite-1.5.2-py3-none-any.whl"
WHEEL_SHA256 = "b9e02df55de8949739de6ba1d196d2ba59cf33c51a76efcfbe5c2f73cdcf99ce"
PREFIX = "robosuite/models/assets/robots/baxter/"


class AssetError(DemoplanError):
    """The robot model is missing and could not be fetched."""


def cache_dir() -> Path:
    """`$DEMOPLAN_ASSETS`, else `$XDG_CACHE_HOME/demoplan` (default `~/.cache/demoplan`)."""
    explicit = os.environ.get("DEMOPLAN_ASSETS")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "demoplan"


def baxter_dir() -> Path:
    return cache_dir() / "robosuite-1.5.2" / "baxter"


def baxter_xml(fetch: bool = True) -> Path:
    """The Baxter MJCF, fetching it first if it is not cached yet."""
    path = baxter_dir() / "robot.xml"
    if not (baxter_dir() / ".complete").exists():
        if not fetch:
            raise AssetError(
                f"the Baxter model is not in {baxter_dir()}; fetch it with: "
                f"{sys.executable} -m demoplan.robots.assets"
            )
        fetch_baxter()
    return path


def fetch_baxter() -> Path:
    """Download the wheel with pip, check it, extract the Baxter files. Idempotent."""
    target = baxter_dir()
    with tempfile.TemporaryDirectory(prefix="demoplan-assets-") as tmp:
        command = [
            sys.executable, "-m", "pip", "download", "--no-deps", "--quiet",
            "--dest", tmp, "robosuite==1.5.2",
        ]  # fmt: skip
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        wheel = Path(tmp) / WHEEL
        if done.returncode != 0 or not wheel.exists():
            reason = (done.stderr.strip().splitlines() or ["no wheel was downloaded"])[-1]
            raise AssetError(
                f"cannot fetch the robot model (robosuite 1.5.2 wheel from the package index): "
                f"{reason}. Check the network to the package index, or place the extracted Baxter "
                f"assets in {target} yourself"
            )
        digest = hashlib.sha256(wheel.read_bytes()).hexdigest()
        if digest != WHEEL_SHA256:
            raise AssetError(
                f"the downloaded {WHEEL} has checksum {digest}, expected {WHEEL_SHA256}; refusing it"
            )
        extract(wheel, target)
    return target


def extract(wheel: Path, target: Path) -> None:
    """The Baxter MJCF and exactly the files it references, written atomically."""
    staging = target.with_name(target.name + ".partial")
    shutil.rmtree(staging, ignore_errors=True)
    with zipfile.ZipFile(wheel) as archive:
        xml = archive.read(PREFIX + "robot.xml").decode()
        files = ["robot.xml", *sorted(set(re.findall(r'file="([^"]+)"', xml)))]
        for relative in files:
            destination = staging / relative
            destination.parent.mkdir(parents=True, exist_ok=True)
            destination.write_bytes(archive.read(PREFIX + relative))
    (staging / ".complete").write_text(f"{WHEEL} {WHEEL_SHA256}\n")
    shutil.rmtree(target, ignore_errors=True)
    staging.rename(target)


if __name__ == "__main__":
    try:
        print(f"Baxter model ready in {baxter_xml().parent}")
    except AssetError as exc:
        print(f"demoplan: error: {exc}", file=sys.stderr)
        sys.exit(2)
