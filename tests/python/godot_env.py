"""Running headless Godot on a small project the test makes, with the built extension."""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
ADDON = REPO / "demo_project" / "addons" / "aip"


def godot_binary() -> Path:
    """The Godot binary tools/setup.sh chose ($GODOT wins)."""
    if os.environ.get("GODOT"):
        return Path(os.environ["GODOT"])
    recorded = REPO / ".deps" / "godot" / "godot_path"
    if not recorded.exists():
        raise RuntimeError(f"{recorded} missing: run tools/setup.sh (make setup) first")
    return Path(recorded.read_text().strip())


@dataclass
class GodotRun:
    returncode: int
    stdout: str
    stderr: str

    @property
    def passes(self) -> list[str]:
        return [line for line in self.stdout.splitlines() if line.startswith("PASS ")]

    @property
    def fails(self) -> list[str]:
        return [line for line in self.stdout.splitlines() if line.startswith("FAIL ")]


def make_project(root: Path, scripts: list[Path]) -> Path:
    """A throw-away Godot project holding the AIP addon (linked) and the given scripts."""
    if not (ADDON / "bin").exists() or not list((ADDON / "bin").glob("libaip.linux.*.so")):
        raise RuntimeError(f"no built extension in {ADDON / 'bin'}: run scons first")
    project = root / "project"
    project.mkdir(parents=True)
    (project / "project.godot").write_text(
        'config_version=5\n\n[application]\nconfig/name="aip-test"\n')
    (project / "addons").mkdir()
    (project / "addons" / "aip").symlink_to(ADDON, target_is_directory=True)
    # Godot loads an extension only once this list names it (normally written by an import).
    (project / ".godot").mkdir()
    (project / ".godot" / "extension_list.cfg").write_text("res://addons/aip/aip.gdextension\n")
    for script in scripts:
        shutil.copy(script, project / script.name)
    return project


def run_godot(project: Path, args: list[str], timeout_s: float = 120) -> GodotRun:
    home = project.parent / "home"
    home.mkdir(exist_ok=True)
    env = dict(os.environ, HOME=str(home), XDG_CONFIG_HOME=str(home / ".config"),
               XDG_DATA_HOME=str(home / ".local/share"), XDG_CACHE_HOME=str(home / ".cache"))
    cmd = [str(godot_binary()), "--headless", "--path", str(project), *args]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env)
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        err = e.stderr.decode() if isinstance(e.stderr, bytes) else (e.stderr or "")
        return GodotRun(124, out, err + f"\n[timed out after {timeout_s} s]")
    return GodotRun(proc.returncode, proc.stdout, proc.stderr)
