"""Tests of the Python module mvrecon (tools/python): each function against the files and the
library results it wraps."""
import filecmp
import os
import pathlib

import numpy as np
import pytest

import mvrecon

SOURCE_DIR = pathlib.Path(os.environ.get("MVR_SOURCE_DIR", pathlib.Path(__file__).parents[2]))
SMOKE = SOURCE_DIR / "datasets-synthetic" / "smoke.json"
# The smoke scene reconstructs to well under this median rotation error (deg); far above it
# the pipeline is broken, not noisy.
MAX_ROTATION_ERROR_DEG = 1.0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke") / "ws"
    reports = mvrecon.reconstruct(str(SMOKE), str(out), config={"features": {"max_features": 3000}},
                                  threads=2, seed=1, skip=["stereo", "hull"])
    return out, {r["name"]: r for r in reports}


def count_data_lines(path):
    with open(path) as f:
        return sum(1 for line in f if line.strip() and not line.startswith("#"))


def test_reconstruct_registers_every_view(run):
    out, reports = run
    assert [n for n in reports] == ["render", "features", "matching", "sparse", "stereo", "hull"]
    assert reports["stereo"]["status"] == "skipped"
    assert reports["hull"]["status"] == "skipped"
    sparse = reports["sparse"]
    assert sparse["status"] == "ran"
    assert isinstance(sparse["seconds"], float) and sparse["seconds"] > 0
    counts, errors = sparse["counts"], sparse["errors"]
    assert isinstance(counts["registered"], int)
    assert counts["registered"] == counts["images"] == reports["render"]["counts"]["images"]
    assert errors["registered_share"] == 1.0
    assert 0 <= errors["rotation_error_deg_median"] < MAX_ROTATION_ERROR_DEG
    assert reports["features"]["counts"]["keypoints_per_image"] <= 3000
    assert (out / "report.json").is_file()


def test_read_model_matches_the_text_files(run):
    out, reports = run
    model_dir = out / "sparse" / "0"
    rec = mvrecon.read_model(str(model_dir))
    n_points = count_data_lines(model_dir / "points3D.txt")
    assert rec.num_points3D() == n_points == reports["sparse"]["counts"]["points3D"]
    xyz = rec.points3D
    assert xyz.shape == (n_points, 3) and xyz.dtype == np.float64
    points = rec.points
    assert points["colors"].shape == (n_points, 3) and points["colors"].dtype == np.uint8
    assert points["errors"].shape == (n_points,)
    assert np.all(points["track_lengths"] >= 2)
    # The first point line of points3D.txt: POINT3D_ID X Y Z R G B ERROR TRACK[]
    with open(model_dir / "points3D.txt") as f:
        first = next(line.split() for line in f if line.strip() and not line.startswith("#"))
    row = int(np.searchsorted(points["ids"], int(first[0])))
    assert points["ids"][row] == int(first[0])
    np.testing.assert_array_equal(xyz[row], [float(v) for v in first[1:4]])
    np.testing.assert_array_equal(points["colors"][row], [int(v) for v in first[4:7]])
    assert points["errors"][row] == float(first[7])
    assert points["track_lengths"][row] == (len(first) - 8) // 2

    images = rec.images
    assert len(images) == count_data_lines(model_dir / "images.txt") // 2
    assert all(im["registered"] for im in images)
    for im in images:
        q = im["qvec"]
        assert abs(np.linalg.norm(q) - 1) < 1e-9
        m = im["cam_from_world"]
        assert m.shape == (3, 4)
        np.testing.assert_allclose(m[:, :3] @ m[:, :3].T, np.eye(3), atol=1e-9)
        np.testing.assert_array_equal(m[:, 3], im["tvec"])
    cameras = rec.cameras
    assert len(cameras) == count_data_lines(model_dir / "cameras.txt")
    with open(model_dir / "cameras.txt") as f:
        cam = next(line.split() for line in f if line.strip() and not line.startswith("#"))
    c = next(c for c in cameras if c["camera_id"] == int(cam[0]))
    assert (c["model"], c["width"], c["height"]) == (cam[1], int(cam[2]), int(cam[3]))
    np.testing.assert_array_equal(c["params"], [float(v) for v in cam[4:]])


def test_write_model_round_trip(run, tmp_path):
    out, _ = run
    model_dir = out / "sparse" / "0"
    rec = mvrecon.read_model(str(model_dir))
    mvrecon.write_model(rec, str(tmp_path / "txt"))
    for name in ["cameras.txt", "images.txt", "points3D.txt"]:
        assert filecmp.cmp(model_dir / name, tmp_path / "txt" / name, shallow=False), name
    mvrecon.write_model(rec, str(tmp_path / "bin"), binary=True)
    assert (tmp_path / "bin" / "cameras.bin").is_file()
    back = mvrecon.read_model(str(tmp_path / "bin"))
    np.testing.assert_array_equal(back.points3D, rec.points3D)
    np.testing.assert_array_equal(back.points["ids"], rec.points["ids"])
    for a, b in zip(back.images, rec.images):
        assert a["name"] == b["name"]
        np.testing.assert_array_equal(a["cam_from_world"], b["cam_from_world"])


def test_evaluate_agrees_with_the_report(run):
    out, reports = run
    estimated = mvrecon.read_model(str(out / "sparse" / "0"))
    truth = mvrecon.read_model(str(out / "scene" / "gt"))
    c = mvrecon.evaluate(estimated, truth)
    errors = reports["sparse"]["errors"]
    assert c["aligned"]
    assert c["num_registered"] == c["num_gt_images"] == reports["sparse"]["counts"]["registered"]
    assert abs(c["rotation_error_deg"]["median"] - errors["rotation_error_deg_median"]) < 1e-9
    assert abs(c["center_error_rel"]["median"] - errors["center_error_rel_median"]) < 1e-9
    assert len(c["images"]) == c["num_gt_images"]


def test_unknown_config_key_raises_naming_it(tmp_path):
    with pytest.raises(mvrecon.OptionError) as e:
        mvrecon.reconstruct(str(SMOKE), str(tmp_path / "ws"),
                            config={"features": {"bogus_key": 3}})
    assert "features.bogus_key" in str(e.value)
    assert "unknown option" in str(e.value)
    assert isinstance(e.value, mvrecon.Error) and isinstance(e.value, RuntimeError)
    assert isinstance(e.value, ValueError)


def test_ill_typed_config_value_raises():
    with pytest.raises(mvrecon.Error, match=r"features\.max_features: expected an integer"):
        mvrecon.reconstruct(str(SMOKE), "/nonexistent-parent/ws",
                            config={"features": {"max_features": "many"}})


def test_unknown_stage_raises():
    with pytest.raises(mvrecon.Error, match="nosuchstage"):
        mvrecon.reconstruct(str(SMOKE), "/nonexistent-parent/ws", config={"nosuchstage": {}})


def test_missing_model_raises_naming_the_path(tmp_path):
    missing = str(tmp_path / "no-such-model")
    with pytest.raises(mvrecon.InputError) as e:
        mvrecon.read_model(missing)
    assert missing in str(e.value)
    assert isinstance(e.value, mvrecon.Error)


def test_extract_features_as_the_stage_does(run):
    out, reports = run
    images = sorted((out / "scene" / "images").iterdir())
    assert len(images) == reports["features"]["counts"]["images"]
    total = 0
    for path in images:
        gray = mvrecon.read_image(str(path), 1)
        assert gray.ndim == 2 and gray.dtype == np.uint8
        f = mvrecon.extract_features(gray, {"max_features": 3000})
        k, d = f["keypoints"], f["descriptors"]
        assert k.shape == (len(k), 4) and k.dtype == np.float32
        assert d.shape == (len(k), 128) and d.dtype == np.uint8
        assert (f["width"], f["height"]) == (gray.shape[1], gray.shape[0])
        assert np.all((k[:, 0] >= 0) & (k[:, 0] < gray.shape[1]))
        assert np.all((k[:, 1] >= 0) & (k[:, 1] < gray.shape[0]))
        total += len(k)
    # The same options and pixels as the features stage of the run: the same keypoints.
    assert total == reports["features"]["counts"]["keypoints"]
    rgb = mvrecon.read_image(str(images[0]), 3)
    assert rgb.shape == gray.shape + (3,)
    assert len(mvrecon.extract_features(rgb)["keypoints"]) > 100


def test_match_features(run):
    out, _ = run
    images = sorted((out / "scene" / "images").iterdir())
    f1 = mvrecon.extract_features(mvrecon.read_image(str(images[0]), 1))
    f2 = mvrecon.extract_features(mvrecon.read_image(str(images[1]), 1))
    d1, d2 = f1["descriptors"], f2["descriptors"]
    # A set against itself: every match is the identity.
    same = mvrecon.match_features(d1, d1)
    assert same.shape[1] == 2 and len(same) >= 0.9 * len(d1)
    np.testing.assert_array_equal(same[:, 0], same[:, 1])
    # Neighbouring views: matches in range, mutual (no index twice), sorted by the first.
    m = mvrecon.match_features(d1, d2)
    assert len(m) > 50
    assert m[:, 0].max() < len(d1) and m[:, 1].max() < len(d2)
    assert len(np.unique(m[:, 0])) == len(m) and len(np.unique(m[:, 1])) == len(m)
    assert np.all(np.diff(m[:, 0].astype(np.int64)) > 0)
    assert len(mvrecon.match_features(d1, d2, max_ratio=0.5)) < len(m)


def test_feature_option_errors():
    image = np.zeros((64, 64), np.uint8)
    with pytest.raises(mvrecon.OptionError, match=r"features\.bogus: unknown option"):
        mvrecon.extract_features(image, {"bogus": 1})
    with pytest.raises(mvrecon.OptionError, match="detector"):
        mvrecon.extract_features(image, {"detector": "nope"})
    with pytest.raises(mvrecon.OptionError, match="image"):
        mvrecon.extract_features(np.zeros((4, 4, 2), np.uint8))
    with pytest.raises(mvrecon.InputError, match="no-such.png"):
        mvrecon.read_image("/nonexistent/no-such.png")


def rotation_angle_deg(r):
    return np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)))


def test_two_view_geometry_against_the_true_poses(run):
    out, _ = run
    truth = mvrecon.read_model(str(out / "scene" / "gt"))
    cameras = {c["camera_id"]: c for c in truth.cameras}
    gt_images = sorted(truth.images, key=lambda im: im["name"])
    im1, im2 = gt_images[0], gt_images[1]
    f = [mvrecon.extract_features(mvrecon.read_image(str(out / "scene" / "images" / im["name"]), 1))
         for im in (im1, im2)]
    matches = mvrecon.match_features(f[0]["descriptors"], f[1]["descriptors"])
    g = mvrecon.two_view_geometry(f[0]["keypoints"], f[1]["keypoints"], matches,
                                  cameras[im1["camera_id"]], cameras[im2["camera_id"]])
    assert g["config"] == "calibrated"
    assert g["num_raw_matches"] == len(matches)
    inliers = g["inlier_matches"]
    assert 30 < len(inliers) <= len(matches)
    r1, t1 = im1["cam_from_world"][:, :3], im1["cam_from_world"][:, 3]
    r2, t2 = im2["cam_from_world"][:, :3], im2["cam_from_world"][:, 3]
    true_r = r2 @ r1.T
    true_t = t2 - true_r @ t1
    est = g["cam2_from_cam1"]
    assert rotation_angle_deg(est[:, :3] @ true_r.T) < 1.0
    cos = est[:, 3] @ true_t / (np.linalg.norm(est[:, 3]) * np.linalg.norm(true_t))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))) < 5.0
    # Without intrinsics (guessed from the image size): not the calibrated model.
    w, h = cameras[im1["camera_id"]]["width"], cameras[im1["camera_id"]]["height"]
    u = mvrecon.two_view_geometry(f[0]["keypoints"], f[1]["keypoints"], matches, (w, h), (w, h))
    assert u["config"] != "calibrated" and len(u["inlier_matches"]) > 30
    with pytest.raises(mvrecon.OptionError, match="matches"):
        mvrecon.two_view_geometry(f[0]["keypoints"], f[1]["keypoints"],
                                  np.array([[0, len(f[1]["keypoints"])]]), (w, h), (w, h))
