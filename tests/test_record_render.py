"""What the viewer draws: robot meshes it can import (Baxter's polygon COLLADA converted), and
headless renders of the shipped scenes (slow; they need Mesa's lavapipe Vulkan driver, apt
``mesa-vulkan-drivers``, and skip without it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from geograsp.model import build_model, load_scene
from geograsp.pipeline.record import write_recording
from geograsp.pipeline.record.meshes import needs_conversion

ROOT = Path(__file__).resolve().parents[1]
rerun_chunk = pytest.importorskip("rerun.chunk")


def _analysis_recording(scene: str, out: Path) -> Path:
    from geograsp.analysis.analyze import analyze

    gm = build_model(load_scene(ROOT / "urdf/scenes" / scene))
    a = analyze(gm.linearize(), [c.rows for c in gm.contacts])
    return write_recording(out, gm, a)


def _blobs(path: Path) -> dict[str, bytes]:
    out = {}
    stream = rerun_chunk.RrdReader(str(path)).stream()
    for c in stream.filter(components="Asset3D:blob").to_chunks():
        col = c.to_record_batch().column("Asset3D:blob")
        while hasattr(col, "flatten") and not pa.types.is_integer(col.type):
            col = col.flatten()  # list<list<uint8>> -> uint8
        out[str(c.entity_path)] = np.asarray(col, dtype=np.uint8).tobytes()
    return out


def test_baxter_meshes_reach_the_file_in_a_form_the_viewer_imports(tmp_path: Path) -> None:
    """Baxter's arm, head and pedestal meshes are polygon COLLADA, which the 0.41 viewer drops
    ("references unknown geometry S0-mesh"): they are in the file as GLB, one a visual."""
    path = _analysis_recording("baxter_hug.yaml", tmp_path / "baxter.rrd")
    blobs = _blobs(path)
    visual = {k: v for k, v in blobs.items() if "/visual_geometries/" in k}
    for link in ("left_upper_shoulder", "right_wrist", "left_upper_forearm", "head"):
        assert any(f"/{link}/" in k for k in visual), link
    assert not [k for k, b in blobs.items() if b"<polylist" in b or b"<polygons" in b]
    assert sum(b[:4] == b"glTF" for b in visual.values()) >= 14


def test_only_polygon_or_turned_collada_is_converted(tmp_path: Path) -> None:
    """Polygon COLLADA (dropped by the viewer) and COLLADA tagged Y-up (turned by the viewer,
    not by URDF tools: Baxter's torso lay on its back) are converted; Z-up triangle COLLADA is
    left as it is. The converted torso keeps its vertices: upright, 0.94 m tall along z."""
    import trimesh

    from geograsp.model.erd import erd_share_dir
    from geograsp.pipeline.record.meshes import _glb

    robots = erd_share_dir() / "example-robot-data" / "robots"
    torso = robots / "baxter_description/meshes/torso/base_link.DAE"
    assert needs_conversion(robots / "baxter_description/meshes/upper_shoulder/S0.DAE")
    assert needs_conversion(torso)
    assert not needs_conversion(robots / "panda_description/meshes/visual/link1.dae")
    out = tmp_path / "torso.glb"
    out.write_bytes(_glb(str(torso), torso.stat().st_mtime_ns))
    lo, hi = trimesh.load(str(out), force="scene").bounds
    # glTF is Y-up by convention; trimesh reads the vertices back as written, z up as in the URDF
    assert hi[2] - lo[2] == pytest.approx(0.937, abs=0.01)
    assert hi[1] - lo[1] == pytest.approx(0.672, abs=0.01)


def _lavapipe() -> bool:
    icd = Path("/usr/share/vulkan/icd.d")
    return icd.is_dir() and any("lvp" in p.name for p in icd.iterdir())


needs_renderer = pytest.mark.skipif(
    not _lavapipe(), reason="needs Mesa's lavapipe (apt-get install mesa-vulkan-drivers)"
)


@pytest.mark.slow
@needs_renderer
@pytest.mark.parametrize(
    "scene", ["baxter_hug.yaml", "panda_embrace.yaml", "allegro_cylinder.yaml"]
)
def test_headless_render_imports_every_mesh(scene: str, tmp_path: Path) -> None:
    """The viewer loads the scene's recording without a mesh-import warning, and every view
    of the layout draws something (no view reports a problem)."""
    from geograsp.pipeline.record.screenshot import screenshot

    path = _analysis_recording(scene, tmp_path / "a.rrd")
    shot = screenshot([path], tmp_path / "a.png", settle=2.0)
    importer = [w for w in shot.warnings if "importer" in w or "unknown geometry" in w]
    assert not importer, importer
    assert not [w for w in shot.warnings if "panicked" in w]
    assert shot.views and not [v for v in shot.views if v[2]], shot.views
    from PIL import Image

    img = np.asarray(Image.open(shot.path).convert("L"), dtype=float)
    assert img.shape[0] >= 800 and img.std() > 10  # a real picture, not a blank frame


@pytest.mark.slow
@needs_renderer
def test_view_screenshot_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from geograsp.pipeline.cli import main

    rec = tmp_path / "s.rrd"
    scene = str(ROOT / "urdf/scenes/planar_squeeze.yaml")
    assert main(["simulate", scene, "--duration", "1", "--record", str(rec)]) == 0
    png = tmp_path / "s.png"
    assert main(["view", str(rec), "--screenshot", str(png), "--time", "0.5"]) == 0
    assert png.is_file() and "at sim_time 0.5 s" in capsys.readouterr().out
    # a time outside the recording is clamped, and the line says so
    assert main(["view", str(rec), "--screenshot", str(png), "--time", "7"]) == 0
    out = capsys.readouterr().out
    assert "at sim_time 1 s (--time 7 is outside the recording's 0 to 1 s)" in out
