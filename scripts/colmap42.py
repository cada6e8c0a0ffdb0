"""COLMAP 4.2 (pycolmap 4.2.1) on one folder of images, for `mvrecon bench --datasets` and the
tests labelled colmap. Run it with the python of the venv made by scripts/setup-colmap42.sh.

Steps: CPU SIFT extraction (one camera for the whole folder), exhaustive matching with geometric
verification, then the incremental mapper or the global one (GLOMAP). With --camera-params the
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
    a = p.parse_args(argv)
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
        ("extraction", lambda: extract(pycolmap, a, db_path, known)),
        ("matching", lambda: match(pycolmap, a, db_path)),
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
