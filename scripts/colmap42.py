"""COLMAP 4.2 (pycolmap 4.2.1) on one folder of images, for `mvrecon bench --datasets` and the
tests labelled colmap. Run it with the python of the venv made by scripts/setup-colmap42.sh.

Steps: CPU SIFT extraction (one camera for the whole folder), exhaustive matching with geometric
verification, then the incremental mapper or the global one (GLOMAP). For the stage-swap ablation
of `mvrecon bench --ablation`, --features-from takes another program's keypoints and descriptors
(COLMAP's text feature format, one NAME.txt per image) instead of the extraction, and
--matches-from its matches (COLMAP's raw match list: "NAME1 NAME2", one "IDX1 IDX2" line per
match, a blank line between pairs) instead of the matching; COLMAP's geometric verification then
runs on those matches, as `colmap matches_importer` does. With --camera-params the
intrinsics are known (as COLMAP's --ImageReader.camera_params) and held fixed by every bundle
adjustment; without them COLMAP makes its own focal-length guess and refines the intrinsics.

Writes, below --out:
  database.db        COLMAP's database (removed and made afresh on every run)
  models/N/          what the mapper wrote (COLMAP binary)
  sparse/0/          the model with the most registered images, as COLMAP text
                     (cameras.txt, images.txt, points3D.txt, and COLMAP 4's rigs.txt, frames.txt)
  timings.json       seconds per step (extraction, matching, mapping, total), counts, the final
                     intrinsics and the settings; written even when a step fails ("error")
Progress lines go to stderr. Exit status: 0 a model was written, 1 a step failed or no model,
2 bad arguments.
"""

import argparse
import json
import os
import shutil
import sqlite3
import sys
import time


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--images", required=True, help="folder of images")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--camera-model", default="", help="COLMAP camera model, e.g. PINHOLE")
    p.add_argument("--camera-params", default="",
                   help="known intrinsics p1,p2,... in COLMAP's order (held fixed)")
    p.add_argument("--mapper", default="incremental", choices=["incremental", "global"])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--max-features", type=int, default=8192)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--features-from", default="",
                   help="folder of NAME.txt feature files (COLMAP text) used instead of extraction")
    p.add_argument("--matches-from", default="",
                   help="raw match list used instead of matching (needs --features-from)")
    a = p.parse_args(argv)
    if a.features_from and not os.path.isdir(a.features_from):
        p.error(f"--features-from: no such folder: {a.features_from}")
    if a.matches_from and not a.features_from:
        p.error("--matches-from needs --features-from (the match indices refer to those features)")
    if a.matches_from and not os.path.isfile(a.matches_from):
        p.error(f"--matches-from: no such file: {a.matches_from}")
    if not os.path.isdir(a.images):
        p.error(f"--images: no such folder: {a.images}")
    if a.camera_params and not a.camera_model:
        p.error("--camera-params needs --camera-model")
    if a.camera_params:
        try:
            [float(v) for v in a.camera_params.split(",")]
        except ValueError:
            p.error(f"--camera-params: not a comma-separated list of numbers: {a.camera_params}")
    if a.threads < 1:
        p.error("--threads: must be >= 1")
    if a.max_features < 1:
        p.error("--max-features: must be >= 1")
    return a


def log(msg):
    print(f"colmap42: {msg}", file=sys.stderr, flush=True)


def count_database_images(db_path):
    with sqlite3.connect(db_path) as db:
        return db.execute("SELECT COUNT(*) FROM images").fetchone()[0]


def extract(pycolmap, a, db_path, known):
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = a.camera_model or "SIMPLE_RADIAL"
    if known:
        reader.camera_params = a.camera_params
    ex = pycolmap.FeatureExtractionOptions()
    ex.num_threads = a.threads
    ex.use_gpu = False
    ex.sift.max_num_features = a.max_features
    pycolmap.extract_features(db_path, a.images, camera_mode=pycolmap.CameraMode.SINGLE,
                              reader_options=reader, extraction_options=ex,
                              device=pycolmap.Device.cpu)


def read_feature_text(path):
    """COLMAP's text features: "N D", then N lines "x y scale orientation d_1 ... d_D"."""
    import numpy as np
    with open(path) as f:
        head = f.readline().split()
        if len(head) != 2:
            raise ValueError(f"{path}:1: expected 'N D'")
        n, d = int(head[0]), int(head[1])
        rows = np.loadtxt(f, dtype=np.float64, ndmin=2) if n > 0 else np.zeros((0, 4 + d))
    if rows.shape != (n, 4 + d):
        raise ValueError(f"{path}: {rows.shape[0]} rows of {rows.shape[1] if rows.ndim == 2 else 0} "
                         f"values, the header says {n} of {4 + d}")
    return rows[:, :4].astype(np.float32), rows[:, 4:].astype(np.uint8)


def import_features(pycolmap, a, db_path, known):
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = a.camera_model or "SIMPLE_RADIAL"
    if known:
        reader.camera_params = a.camera_params
    pycolmap.Database.open(db_path).close()  # import_images needs the file to exist
    pycolmap.import_images(db_path, a.images, camera_mode=pycolmap.CameraMode.SINGLE,
                           options=reader)
    db = pycolmap.Database.open(db_path)
    try:
        for image in db.read_all_images():
            path = os.path.join(a.features_from, image.name + ".txt")
            if not os.path.isfile(path):
                raise ValueError(f"{path}: no feature file for image {image.name}")
            keypoints, descriptors = read_feature_text(path)
            db.write_keypoints(image.image_id, keypoints)
            db.write_descriptors(image.image_id, pycolmap.FeatureDescriptors(
                pycolmap.FeatureExtractorType.SIFT, descriptors))
    finally:
        db.close()


def import_matches(pycolmap, a, db_path):
    import numpy as np
    db = pycolmap.Database.open(db_path)
    pairs_path = os.path.join(a.out, "pairs.txt")
    try:
        ids = {image.name: image.image_id for image in db.read_all_images()}
        pairs = []
        with open(a.matches_from) as f:
            blocks = f.read().split("\n\n")
        for block in blocks:
            lines = [line.split() for line in block.strip().split("\n") if line.strip()]
            if not lines:
                continue
            if len(lines[0]) != 2 or lines[0][0] not in ids or lines[0][1] not in ids:
                raise ValueError(f"{a.matches_from}: bad pair line {' '.join(lines[0])}")
            m = np.array([[int(i), int(j)] for i, j in lines[1:]], dtype=np.uint32).reshape(-1, 2)
            db.write_matches(ids[lines[0][0]], ids[lines[0][1]], m)
            pairs.append(f"{lines[0][0]} {lines[0][1]}")
    finally:
        db.close()
    with open(pairs_path, "w") as f:
        f.write("\n".join(pairs) + "\n")
    vo = pycolmap.TwoViewGeometryOptions()
    vo.ransac.random_seed = a.seed
    pycolmap.verify_matches(db_path, pairs_path, options=vo)


def match(pycolmap, a, db_path):
    mo = pycolmap.FeatureMatchingOptions()
    mo.num_threads = a.threads
    mo.use_gpu = False
    vo = pycolmap.TwoViewGeometryOptions()
    vo.ransac.random_seed = a.seed
    pycolmap.match_exhaustive(db_path, matching_options=mo, verification_options=vo,
                              device=pycolmap.Device.cpu)


def incremental_options(pycolmap, a, known):
    o = pycolmap.IncrementalPipelineOptions()
    o.num_threads = a.threads
    o.random_seed = a.seed
    o.mapper.random_seed = a.seed
    o.triangulation.random_seed = a.seed
    if known:
        o.ba_refine_focal_length = False
        o.ba_refine_principal_point = False
        o.ba_refine_extra_params = False
        o.mapper.abs_pose_refine_focal_length = False
        o.mapper.abs_pose_refine_extra_params = False
    return o


def global_options(pycolmap, a, known):
    o = pycolmap.GlobalPipelineOptions()
    o.num_threads = a.threads
    o.random_seed = a.seed
    m = o.mapper
    m.num_threads = a.threads
    m.random_seed = a.seed
    m.rotation_averaging.random_seed = a.seed
    m.global_positioning.random_seed = a.seed
    m.global_positioning.use_gpu = False
    m.bundle_adjustment.ceres.use_gpu = False
    if known:
        m.bundle_adjustment.refine_focal_length = False
        m.bundle_adjustment.refine_principal_point = False
        m.bundle_adjustment.refine_extra_params = False
    return o


def map_images(pycolmap, a, db_path, models_dir, known):
    if a.mapper == "incremental":
        return pycolmap.incremental_mapping(db_path, a.images, models_dir,
                                            incremental_options(pycolmap, a, known))
    return pycolmap.global_mapping(db_path, a.images, models_dir,
                                   global_options(pycolmap, a, known))


def main(argv):
    a = parse_args(argv)
    known = bool(a.camera_params)
    os.makedirs(a.out, exist_ok=True)
    db_path = os.path.join(a.out, "database.db")
    models_dir = os.path.join(a.out, "models")
    sparse_dir = os.path.join(a.out, "sparse")
    for path in (db_path,):
        if os.path.exists(path):
            os.remove(path)
    for path in (models_dir, sparse_dir):
        shutil.rmtree(path, ignore_errors=True)
    os.makedirs(models_dir)
    report = {
        "success": False,
        "error": "",
        "mapper": a.mapper,
        "settings": {
            "camera_model": a.camera_model or "SIMPLE_RADIAL",
            "camera_params": a.camera_params,
            "intrinsics": "known, held fixed" if known else "COLMAP's guess, refined",
            "matching": "exhaustive",
            "threads": a.threads,
            "max_num_features": a.max_features,
            "seed": a.seed,
            "features_from": a.features_from,
            "matches_from": a.matches_from,
        },
        "seconds": {"extraction": 0.0, "matching": 0.0, "mapping": 0.0, "total": 0.0},
        "counts": {},
        "model_dir": "",
    }
    timings_path = os.path.join(a.out, "timings.json")

    def write_report():
        report["seconds"]["total"] = sum(
            report["seconds"][k] for k in ("extraction", "matching", "mapping"))
        tmp = timings_path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(report, f, indent=2)
            f.write("\n")
        os.replace(tmp, timings_path)

    try:
        import pycolmap
    except ImportError as e:
        report["error"] = f"cannot import pycolmap ({e}): run scripts/setup-colmap42.sh"
        write_report()
        log(report["error"])
        return 1
    report["pycolmap_version"] = pycolmap.__version__
    pycolmap.set_random_seed(a.seed)

    steps = [
        ("extraction", lambda: import_features(pycolmap, a, db_path, known) if a.features_from
         else extract(pycolmap, a, db_path, known)),
        ("matching", lambda: import_matches(pycolmap, a, db_path) if a.matches_from
         else match(pycolmap, a, db_path)),
        ("mapping", lambda: map_images(pycolmap, a, db_path, models_dir, known)),
    ]
    models = {}
    for name, step in steps:
        log(f"{name} ({a.mapper} mapper, {a.threads} threads) ...")
        start = time.perf_counter()
        try:
            result = step()
        except Exception as e:  # pycolmap raises plain RuntimeError/ValueError
            report["seconds"][name] = time.perf_counter() - start
            report["error"] = f"{name} failed: {e}"
            write_report()
            log(report["error"])
            return 1
        report["seconds"][name] = time.perf_counter() - start
        log(f"{name} done in {report['seconds'][name]:.2f} s")
        if name == "mapping":
            models = result or {}

    report["counts"]["num_images"] = count_database_images(db_path)
    report["counts"]["num_models"] = len(models)
    if not models:
        report["error"] = "the mapper built no model"
        write_report()
        log(report["error"])
        return 1
    best = max(models.values(), key=lambda r: r.num_reg_images())
    out_model = os.path.join(sparse_dir, "0")
    os.makedirs(out_model)
    best.write_text(out_model)
    camera = next(iter(best.cameras.values()))
    report["counts"].update({
        "num_registered": best.num_reg_images(),
        "num_points3D": best.num_points3D(),
        "mean_track_length": best.compute_mean_track_length(),
        "mean_reprojection_error_px": best.compute_mean_reprojection_error(),
    })
    report["camera"] = {"model": camera.model.name, "params": [float(v) for v in camera.params]}
    report["model_dir"] = out_model
    report["success"] = True
    write_report()
    log(f"{best.num_reg_images()} of {report['counts']['num_images']} images registered, "
        f"{best.num_points3D()} points; wrote {out_model} and {timings_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
