"""OpenCV reference for the calibration tests: the same corners through cv2.calibrateCamera.

Input: the JSON written by the calibration tests with CALIB_EXPORT=path (per camera: the true and nominal
intrinsics and, per view, the target-frame object points and the detected image points, 0.3 px noise
included). OpenCV fits intrinsics only (plus one free board pose per view), model k1 k2 p1 p2
(CALIB_FIX_K3), once without an initial guess and once from the nominal intrinsics.

Run: <peer venv>/bin/python perception/tests/calibration_opencv.py corners.json (the peer venv is
../shared/peers/.venv here; needs opencv-contrib-python and numpy)
"""
import json
import sys
import time

import cv2
import numpy as np


def fit(cam, use_guess):
    obj = [np.asarray(v["obj"], np.float32) for v in cam["views"]]
    img = [np.asarray(v["img"], np.float32) for v in cam["views"]]
    t, n = cam["truth"], cam["nominal"]
    size = (t["width"], t["height"])
    flags = cv2.CALIB_FIX_K3
    K0 = np.array([[n["fx"], 0, n["cx"]], [0, n["fy"], n["cy"]], [0, 0, 1]], np.float64)
    d0 = np.array([n["k1"], n["k2"], n["p1"], n["p2"], 0.0])
    if use_guess:
        flags |= cv2.CALIB_USE_INTRINSIC_GUESS
    else:
        K0, d0 = None, None
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    t0 = time.perf_counter()
    rms, K, dist, rvecs, tvecs, std_in, _, _ = cv2.calibrateCameraExtended(obj, img, size, K0, d0, flags=flags, criteria=crit)
    ms = 1e3 * (time.perf_counter() - t0)
    norms = []
    for o, i, r, tv in zip(obj, img, rvecs, tvecs):
        p, _ = cv2.projectPoints(o.reshape(-1, 1, 3), r, tv, K, dist)
        norms.append(np.linalg.norm(p.reshape(-1, 2) - i, axis=1))
    norms = np.concatenate(norms)
    d = dist.ravel()
    err = {
        "fx": K[0, 0] - t["fx"], "fy": K[1, 1] - t["fy"], "cx": K[0, 2] - t["cx"], "cy": K[1, 2] - t["cy"],
        "k1": d[0] - t["k1"], "k2": d[1] - t["k2"], "p1": d[2] - t["p1"], "p2": d[3] - t["p2"],
    }
    return {
        "views": len(obj), "corners": int(sum(len(o) for o in obj)), "rms_px": float(rms),
        "mean_px": float(norms.mean()), "ms": ms,
        "max_fc_err_px": float(max(abs(err[k]) for k in ("fx", "fy", "cx", "cy"))),
        "err": {k: float(v) for k, v in err.items()},
        "std_fx_px": float(std_in.ravel()[0]), "std_cx_px": float(std_in.ravel()[2]),
    }


def main():
    data = json.load(open(sys.argv[1]))
    out = {"opencv": cv2.__version__}
    for name in ("ir", "rgb"):
        out[name] = {"no_guess": fit(data[name], False), "nominal_guess": fit(data[name], True)}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
