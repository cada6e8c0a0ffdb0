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


def test_match_features_takes_the_matching_stage_options(run):
    out, _ = run
    images = sorted((out / "scene" / "images").iterdir())
    d1 = mvrecon.extract_features(mvrecon.read_image(str(images[0]), 1))["descriptors"]
    d2 = mvrecon.extract_features(mvrecon.read_image(str(images[1]), 1))["descriptors"]
    default = mvrecon.match_features(d1, d2)
    # The dict is the config's "matching" section: a stricter ratio keeps fewer matches, the
    # keyword argument says the same, and the FLANN matcher finds nearly the brute force's.
    strict = mvrecon.match_features(d1, d2, {"max_ratio": 0.5})
    assert 0 < len(strict) < len(default)
    np.testing.assert_array_equal(strict, mvrecon.match_features(d1, d2, max_ratio=0.5))
    np.testing.assert_array_equal(strict, mvrecon.match_features(d1, d2, {"max_ratio": 0.9},
                                                                 max_ratio=0.5))
    flann = mvrecon.match_features(d1, d2, {"matcher": "flann"})
    common = len(set(map(tuple, flann)) & set(map(tuple, default)))
    assert common >= 0.9 * len(default)
    # Options of the stage that do not concern two descriptor sets are accepted as in a config.
    np.testing.assert_array_equal(default, mvrecon.match_features(d1, d2, {"window": 3}))


def cli_message(tmp_path, config):
    """The CLI's error message for a --config file, or None without the binary."""
    binary = pathlib.Path.cwd() / "bin" / "mvrecon"
    if not binary.is_file():
        return None
    import json
    import subprocess
    path = tmp_path / "c.json"
    path.write_text(json.dumps(config))
    r = subprocess.run([str(binary), "-q", "plan", str(SMOKE), "--out", str(tmp_path / "ws"),
                        "--config", str(path)], capture_output=True, text=True)
    assert r.returncode != 0
    return r.stderr


@pytest.mark.parametrize("section, message", [
    ({"bogus": 1}, r"matching\.bogus: unknown option"),
    ({"max_ratio": "high"}, r"matching\.max_ratio"),
    ({"max_ratio": 1.5}, r"matching\.max_ratio"),
    ({"matcher": "nope"}, r"matching\.matcher"),
])
def test_match_features_option_errors_are_the_clis(tmp_path, section, message):
    d = np.zeros((8, 128), np.uint8)
    with pytest.raises(mvrecon.OptionError, match=message) as e:
        mvrecon.match_features(d, d, section)
    cli = cli_message(tmp_path, {"matching": section})
    if cli is not None:
        # The same message, after the name of where the options came from (the dict: "options").
        source, text = str(e.value).split(": ", 1)
        assert source == "options"
        assert text in cli, (text, cli)
    with pytest.raises(mvrecon.OptionError, match=r"matching\.max_ratio"):
        mvrecon.match_features(d, d, max_ratio=-1.0)


def build_model(seed=0):
    """A model made from numpy arrays: two cameras, three posed images (one unregistered), points
    seen in two or three of them."""
    rng = np.random.default_rng(seed)
    rec = mvrecon.Reconstruction()
    rec.add_camera(1, "PINHOLE", 640, 480, [500.0, 510.0, 320.0, 240.0])
    rec.add_camera(2, "SIMPLE_RADIAL", 800, 600, [600.0, 400.0, 300.0, -0.05])
    n = 40
    xyz = rng.uniform(-1, 1, (n, 3)) + [0, 0, 5]
    poses = {1: ([1.0, 0, 0, 0], [0.0, 0, 0], 1), 2: ([0.99, 0.0, 0.14, 0.0], [-0.5, 0, 0.1], 1),
             3: ([0.98, 0.05, -0.19, 0.0], [0.6, 0.1, 0.0], 2)}
    for image_id, (q, t, cam) in poses.items():
        points2D = rng.uniform(0, 480, (n + 5, 2))  # the last five observe nothing
        rec.add_image(image_id, f"views/im{image_id}.png", cam, q, t, points2D)
    rec.add_image(4, "unregistered.png", 2, points2D=rng.uniform(0, 400, (3, 2)))
    tracks = []
    for i in range(n):
        seen = [1, 2, 3] if i % 2 else [1, 3]
        tracks.append(np.array([[image_id, i] for image_id in seen]))
    colors = rng.integers(0, 256, (n, 3), dtype=np.uint8)
    ids = rec.add_points3D(xyz, tracks, colors)
    return rec, xyz, tracks, colors, ids


def assert_models_equal(a, b, atol):
    assert [c["camera_id"] for c in a.cameras] == [c["camera_id"] for c in b.cameras]
    for ca, cb in zip(a.cameras, b.cameras):
        assert (ca["model"], ca["width"], ca["height"]) == (cb["model"], cb["width"], cb["height"])
        np.testing.assert_allclose(ca["params"], cb["params"], rtol=0, atol=atol)
    # COLMAP's model files hold the registered images only.
    registered_a = [im for im in a.images if im["registered"]]
    registered_b = [im for im in b.images if im["registered"]]
    assert len(registered_a) == len(registered_b)
    for ia, ib in zip(registered_a, registered_b):
        for key in ["image_id", "name", "camera_id", "registered", "num_points3D"]:
            assert ia[key] == ib[key], key
        if ia["registered"]:
            np.testing.assert_allclose(ia["cam_from_world"], ib["cam_from_world"], rtol=0,
                                       atol=atol)
        np.testing.assert_allclose(ia["points2D"], ib["points2D"], rtol=0, atol=atol)
        np.testing.assert_array_equal(ia["point3D_ids"], ib["point3D_ids"])
    pa, pb = a.points, b.points
    np.testing.assert_array_equal(pa["ids"], pb["ids"])
    np.testing.assert_allclose(pa["xyz"], pb["xyz"], rtol=0, atol=atol)
    np.testing.assert_array_equal(pa["colors"], pb["colors"])
    for ta, tb in zip(pa["tracks"], pb["tracks"]):
        np.testing.assert_array_equal(ta[np.lexsort(ta.T)], tb[np.lexsort(tb.T)])


def test_model_built_from_numpy_round_trips(tmp_path):
    rec, xyz, tracks, colors, ids = build_model()
    assert (rec.num_cameras(), rec.num_images(), rec.num_reg_images(), rec.num_points3D()) == \
        (2, 4, 3, 40)
    assert len(np.unique(ids)) == 40
    # What was put in is what the model gives back.
    np.testing.assert_array_equal(rec.points3D, xyz[np.argsort(ids)])
    np.testing.assert_array_equal(rec.points["colors"], colors[np.argsort(ids)])
    im2 = next(im for im in rec.images if im["image_id"] == 2)
    assert im2["num_points2D"] == 45 and im2["num_points3D"] == 20
    q = np.array([0.99, 0.0, 0.14, 0.0])
    np.testing.assert_allclose(im2["qvec"], q / np.linalg.norm(q), atol=1e-15)
    assert np.all(im2["point3D_ids"][40:] == -1) and np.all(im2["point3D_ids"][1:40:2] > 0)
    assert not next(im for im in rec.images if im["image_id"] == 4)["registered"]
    rec.update_point_errors()
    assert np.all(rec.points["errors"] > 0)  # random 2-D points do not fit the projections
    # Written and read back: text (as printed, to its digits) and binary (exact).
    mvrecon.write_model(rec, str(tmp_path / "txt"))
    assert_models_equal(mvrecon.read_model(str(tmp_path / "txt")), rec, atol=1e-9)
    mvrecon.write_model(rec, str(tmp_path / "bin"), binary=True)
    assert_models_equal(mvrecon.read_model(str(tmp_path / "bin")), rec, atol=0)
    # ... and the round trip is checked: another model is not equal.
    other, *_ = build_model(seed=1)
    with pytest.raises(AssertionError):
        assert_models_equal(mvrecon.read_model(str(tmp_path / "bin")), other, atol=1e-9)


def test_building_a_model_refuses_bad_arguments_and_leaves_it_unchanged():
    rec, *_ = build_model()
    before = rec.num_points3D()
    cases = [
        (lambda: rec.add_camera(1, "PINHOLE", 640, 480, [1.0, 1, 1, 1]), "camera_id"),
        (lambda: rec.add_camera(9, "NO_SUCH_MODEL", 640, 480, [1.0]), "unknown camera model"),
        (lambda: rec.add_camera(9, "PINHOLE", 640, 480, [500.0, 500.0]), "params"),
        (lambda: rec.add_image(1, "new.png", 1), "image_id"),
        (lambda: rec.add_image(9, "views/im1.png", 1), "taken"),
        (lambda: rec.add_image(9, "new.png", 7), "no camera 7"),
        (lambda: rec.add_image(9, "new.png", 1, [1.0, 0, 0, 0]), "tvec"),
        (lambda: rec.add_image(9, "new.png", 1, [0.0, 0, 0, 0], [0.0, 0, 0]), "qvec"),
        (lambda: rec.add_image(9, "new.png", 1, points2D=np.zeros((3, 3))), "points2D"),
        (lambda: rec.add_points3D(np.zeros((2, 3)), [np.array([[1, 41], [2, 41]])]), "tracks"),
        (lambda: rec.add_points3D(np.zeros((1, 3)), [np.array([[1, 41], [8, 0]])]), "no image 8"),
        (lambda: rec.add_points3D(np.zeros((1, 3)), [np.array([[1, 41], [2, 99]])]),
         "no 2-D point 99"),
        (lambda: rec.add_points3D(np.zeros((1, 3)), [np.array([[1, 0], [2, 41]])]),
         "already observes"),
        (lambda: rec.add_points3D(np.zeros((2, 3)), [np.array([[1, 41], [2, 41]]),
                                                     np.array([[1, 41], [3, 41]])]),
         "in two tracks"),
        (lambda: rec.add_point3D([0.0, 0, 0], np.array([[1, 42], [2, 42]]), [0, 0, 300]), "color"),
    ]
    for call, message in cases:
        with pytest.raises(mvrecon.OptionError, match=message):
            call()
    assert rec.num_points3D() == before and rec.num_cameras() == 2 and rec.num_images() == 4
    # The checks do not refuse what is fine.
    new_id = rec.add_point3D([0.0, 0, 5], np.array([[1, 41], [2, 41]]), [10, 20, 30])
    assert rec.num_points3D() == before + 1 and new_id not in set(rec.points["ids"][:-1])
