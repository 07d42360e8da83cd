"""The shifted test domain: ranges disjoint from training, same scenes and labels, deterministic pixels."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from clients.sim import DatasetConfig, Renderer, export_dataset
from clients.sim.dataset import random_scene
from clients.sim.domain_shift import DomainShiftConfig, apply_shift, backdrop, sample_shift
from clients.sim.nuisance import TRAINING_LIGHTING, sample_lighting
from clients.sim.state import Lighting

N_DRAWS = 400


def _factors(light: Lighting) -> dict[str, float]:
    """The lighting factors as an image sees them, read back from the light itself."""
    d = np.asarray(light.direction)
    return {
        "elevation_deg": math.degrees(math.asin(d[2] / np.linalg.norm(d))),
        "cast": 1.0 - min(light.color),
        "ambient": light.ambient,
        "diffuse": light.diffuse,
    }


def _envelope(lights: list[Lighting]) -> dict[str, tuple[float, float]]:
    rows = [_factors(light) for light in lights]
    return {k: (min(r[k] for r in rows), max(r[k] for r in rows)) for k in rows[0]}


def test_shifted_lighting_lies_outside_every_training_draw(world) -> None:
    training = _envelope([sample_lighting(np.random.default_rng([0, k])) for k in range(N_DRAWS)])
    cfg = DomainShiftConfig()
    draws = [
        sample_shift(np.random.default_rng([0, k, 1]), cfg, world.spec.table.color, 320)
        for k in range(N_DRAWS)
    ]
    shifted = _envelope([d.light for d in draws])
    # low sun, stronger cast, darker ambient, harsher diffuse: no overlap with any training draw
    assert shifted["elevation_deg"][1] < training["elevation_deg"][0]
    assert shifted["cast"][0] > training["cast"][1]
    assert shifted["ambient"][1] < training["ambient"][0]
    assert shifted["diffuse"][0] > training["diffuse"][1]
    # and the draws cover the declared ranges, which are the ones training is checked against
    assert training["elevation_deg"][0] >= TRAINING_LIGHTING.elevation_deg[0] - 1e-9
    assert shifted["elevation_deg"][1] <= cfg.light_elevation_deg[1] + 1e-9
    assert {d.blur for d in draws} == {"gaussian", "motion"}
    assert all(d.light.shadows for d in draws)


def test_shifted_table_backdrop_and_camera_are_never_training_values(world) -> None:
    cfg = DomainShiftConfig()
    table = world.spec.table.color
    draws = [sample_shift(np.random.default_rng([7, k, 1]), cfg, table, 320) for k in range(N_DRAWS)]
    assert min(math.dist(d.table_color, table) for d in draws) >= cfg.table_min_distance
    # training: no blur, gain 1, no noise, gamma 1, JPEG 92
    assert min(d.blur_px for d in draws) >= min(cfg.gaussian_sigma_px[0], cfg.motion_length_px[0])
    assert all(not 0.88 < d.gain < 1.2 for d in draws)
    assert all(not 0.85 < d.gamma < 1.15 for d in draws)
    assert min(d.noise_sigma_dn for d in draws) >= 3.0
    assert max(d.jpeg_quality for d in draws) <= 45 < DatasetConfig().jpeg_quality
    # the training backdrop is white; the shifted one never comes near it
    assert max(float(backdrop(60, 80, d, cfg.backdrop_value[1]).max()) for d in draws[:50]) <= 0.70


def test_training_renders_have_a_white_backdrop(world, renderer: Renderer) -> None:
    state, camera, nz = random_scene(world, np.random.default_rng([0, 3]))
    res = renderer.render(state, camera, nz, claims=())
    assert (res.rgb[res.seg == 0] == 255).all()


def test_a_config_that_overlaps_training_is_refused() -> None:
    with pytest.raises(ValueError, match="ambient"):
        DomainShiftConfig(ambient=(0.3, 0.4))
    with pytest.raises(ValueError, match="light_elevation_deg"):
        DomainShiftConfig(light_elevation_deg=(10.0, 30.0))
    with pytest.raises(ValueError, match="gain_low"):
        DomainShiftConfig(gain_low=(0.8, 1.0))
    with pytest.raises(ValueError, match="domain"):
        DatasetConfig(domain="cloudy")


def test_apply_shift_changes_pixels_only(world, renderer: Renderer) -> None:
    state, camera, nz = random_scene(world, np.random.default_rng([4, 0]))
    res = renderer.render(state, camera, nz, claims=())
    params = sample_shift(np.random.default_rng(1), DomainShiftConfig(), world.spec.table.color, 320)
    out = apply_shift(res.rgb, res.seg, params, world.spec.table.color)
    assert out.shape == res.rgb.shape and out.dtype == np.uint8
    assert float(np.abs(out.astype(int) - res.rgb.astype(int)).mean()) > 10
    again = apply_shift(res.rgb, res.seg, params, world.spec.table.color)
    assert np.array_equal(out, again)  # noise and backdrop come from the stored seeds


def _digest(root: Path, sub: str) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted((root / sub).rglob("*")) if p.is_file()}  # fmt: skip


@pytest.fixture(scope="module")
def exports(world, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("domains")
    cfg = {
        "n_images": 14,
        "seed": 9,
        "width": 160,
        "height": 120,
        "pairs_frac": 0.6,
        "test_confusable_frac": 1.0,
    }
    export_dataset(world, base / "same", DatasetConfig(**cfg))
    export_dataset(world, base / "shifted", DatasetConfig(**cfg, domain="shifted"))
    return base / "same", base / "shifted"


def test_shifted_export_holds_the_same_scenes_and_labels(exports: tuple[Path, Path]) -> None:
    same, shifted = exports
    for sub in ("labels", "masks"):
        assert _digest(same, sub) == _digest(shifted, sub) and _digest(same, sub)
    assert (same / "pairs.jsonl").read_text() == (shifted / "pairs.jsonl").read_text()
    diffs = []
    for img in sorted(same.glob("images/*/*.jpg")):
        a = cv2.imread(str(img)).astype(int)
        b = cv2.imread(str(shifted / img.relative_to(same))).astype(int)
        diffs.append(float(np.abs(a - b).mean()))
    assert min(diffs) > 10
    meta = json.loads(next(shifted.glob("meta/*/*.json")).read_text())
    assert meta["domain_shift"]["jpeg_quality"] <= 45
    assert meta["nuisance"]["light"] == meta["domain_shift"]["light"]
    assert "domain_shift" not in json.loads(next(same.glob("meta/*/*.json")).read_text())
    config = json.loads((shifted / "config.json").read_text())
    assert config["domain"] == "shifted" and config["shift"]["ambient"] == [0.22, 0.32]


def test_labels_match_an_undegraded_render_of_the_stored_scene(world, exports: tuple[Path, Path]) -> None:
    from scipy.spatial.transform import Rotation

    from clients.sim.camera import CameraSpec
    from clients.sim.state import AssemblyState, Nuisance

    _, shifted = exports
    label = sorted(shifted.glob("labels/*/*.txt"))[0]
    meta = json.loads((shifted / "meta" / label.parent.name / f"{label.stem}.json").read_text())
    cam = meta["camera"]
    up = -Rotation.from_quat(cam["pose"]["orientation"]).as_matrix()[:, 1]  # OpenCV y points down
    camera = CameraSpec.look_at(cam["eye"], cam["target"], up=up, fov_deg=cam["fov_deg"])
    nz = Nuisance.model_validate(meta["nuisance"]).model_copy(update={"light": Lighting()})  # plain light
    with Renderer(world, 160, 120) as r:
        res = r.render(AssemblyState.model_validate(meta["state"]), camera, nz, claims=())
    boxes = sorted(
        (world.part_ids.index(lab), b)
        for lab, b in res.boxes.items()
        if lab in world.spec.parts and res.pixel_counts[lab] >= 30
    )
    rows = [line.split() for line in label.read_text().splitlines()]
    assert [int(r[0]) for r in rows] == [c for c, _ in boxes]
    for row, (_, b) in zip(rows, boxes, strict=True):
        assert float(row[1]) == pytest.approx((b[0] + b[2]) / 2 / 160, abs=1e-5)
        assert float(row[4]) == pytest.approx((b[3] - b[1]) / 120, abs=1e-5)


def test_shifted_export_is_deterministic(world, exports: tuple[Path, Path], tmp_path: Path) -> None:
    _, shifted = exports
    cfg = {
        "n_images": 14,
        "seed": 9,
        "width": 160,
        "height": 120,
        "pairs_frac": 0.6,
        "test_confusable_frac": 1.0,
    }
    export_dataset(world, tmp_path / "again", DatasetConfig(**cfg, domain="shifted"))
    assert _digest(tmp_path / "again", "images") == _digest(shifted, "images")


def test_the_module_table_states_the_configured_ranges(world) -> None:
    import colorsys

    from clients.sim import domain_shift

    doc = domain_shift.__doc__ or ""
    cfg = DomainShiftConfig()

    def span(r: tuple[float, float]) -> str:
        return f"{r[0]:g}-{r[1]:g}"

    shifted = [getattr(cfg, f.name) for f in domain_shift.DomainShiftConfig.__dataclass_fields__.values()]
    ranges = [r for r in shifted if isinstance(r, tuple)]
    train = TRAINING_LIGHTING
    ranges += [train.elevation_deg, train.ambient, train.diffuse, train.specular, (0.0, max(train.cast))]
    missing = [span(r) for r in ranges if span(r) not in doc]
    assert not missing, f"the module table does not state {missing}"
    assert f"{DatasetConfig().jpeg_quality} |" in doc
    saturation = colorsys.rgb_to_hsv(*world.spec.table.color)[1]
    assert f"saturation {saturation:.2f}" in doc
