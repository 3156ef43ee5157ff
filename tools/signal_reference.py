#!/usr/bin/env python3
"""Reference numbers for talus-signal from OpenSim 4.6's own classes (and SciPy).

Run with the OpenSim Python (e.g. /work/.venv-osim/bin/python tools/signal_reference.py).
Writes small JSON fixtures to crates/talus-signal/tests/fixtures/:

  gcv_synthetic.json    opensim.GCVSplineSet(degree, storage, error_variance) on synthetic
                        data: coefficients and derivatives 0..degree+1 at knots, between
                        knots and outside the data range.
  storage_synthetic.json opensim.Storage.pad / lowpassIIR / resample on synthetic data.
  butterworth.json      scipy.signal.filtfilt(*butter(order, fc, fs=fs), x) (not OpenSim).
  walk1_pipeline.json   InverseDynamicsTool's coordinate processing replicated with OpenSim's
                        classes on subject01_walk1_ik.mot (pad, lowpassIIR(6),
                        convertDegreesToRadians, GCVSplineSet(5)), plus the unfiltered path,
                        plus ExternalForce functions of subject01_walk1_grf.mot.

walk1_pipeline.json holds numbers derived from the OpenSim example data in $TALUS_SHARED
(default ../shared next to the repository): values only, not the data files.
All floats are written with repr(), which round-trips exactly.
"""

import json
import os
import sys

import numpy as np
import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
OUT = os.path.join(REPO, "crates", "talus-signal", "tests", "fixtures")
SHARED = os.environ.get("TALUS_SHARED", os.path.join(REPO, "..", "shared"))
DATA = os.path.join(SHARED, "data", "opensim")


def make_storage(time, columns, labels=None):
    st = osim.Storage()
    lab = osim.ArrayStr()
    lab.append("time")
    labels = labels or [f"c{i}" for i in range(len(columns))]
    for name in labels:
        lab.append(name)
    st.setColumnLabels(lab)
    for r, t in enumerate(time):
        st.append(float(t), osim.Vector([float(c[r]) for c in columns]))
    return st


def storage_table(st):
    n = st.getSize()
    nc = st.getSmallestNumberOfStates()
    time = [st.getStateVector(i).getTime() for i in range(n)]
    cols = [[st.getStateVector(i).getData().get(c) for i in range(n)] for c in range(nc)]
    return time, cols


def deriv(f, order, t):
    v = osim.Vector(1, float(t))
    if order == 0:
        return f.calcValue(v)
    return f.calcDerivative(osim.StdVectorInt([0] * order), v)


def gcv_case(x, y, degree, err_var, label):
    st = make_storage(x, [y])
    gs = osim.GCVSplineSet(degree, st, err_var)
    f = gs.get(0)
    g = osim.GCVSpline.safeDownCast(f)
    coefs = [g.getCoefficients().get(i) for i in range(g.getCoefficients().getSize())]
    # knots, midpoints, and points outside the data range
    t = list(x[::3]) + list(0.5 * (x[1:] + x[:-1]))[::4]
    span = x[-1] - x[0]
    t += [x[0] - 0.05 * span, x[-1] + 0.05 * span, x[-1]]
    derivs = [[deriv(f, k, ti) for ti in t] for k in range(degree + 2)]
    return {
        "label": label,
        "degree": degree,
        "error_variance": err_var,
        "x": list(map(float, x)),
        "y": list(map(float, y)),
        "coefficients": coefs,
        "t": list(map(float, t)),
        "derivatives": derivs,
    }


def gcv_synthetic():
    rng = np.random.default_rng(20260821)
    cases = []
    n = 40
    x = np.cumsum(rng.uniform(0.5, 1.5, n)) * 0.01
    y = np.sin(2 * np.pi * 1.3 * x / x[-1]) + 0.05 * rng.standard_normal(n)
    for degree in (1, 3, 5, 7):
        for ev in (0.0, -1.0, 0.01):
            cases.append(gcv_case(x, y, degree, ev, f"noisy sine, degree {degree}, ev {ev}"))
    # minimal number of points for each degree, smooth data
    for degree in (1, 3, 5, 7):
        m = (degree + 1) // 2
        xm = np.linspace(0.0, 1.0, 2 * m) ** 1.3
        ym = np.cos(3 * xm)
        cases.append(gcv_case(xm, ym, degree, 0.0, f"minimal n, degree {degree}"))
    # 1 ms-rounded 60 Hz times (like the trc), quintic
    xt = np.round(np.arange(30) / 60.0, 3)
    yt = 10 * np.sin(4 * xt) + 0.01 * rng.standard_normal(30)
    cases.append(gcv_case(xt, yt, 5, 0.0, "rounded 60 Hz times, quintic"))
    return {"cases": cases}


def storage_synthetic():
    rng = np.random.default_rng(7)
    out = {}
    # pad, including pad >= size (OpenSim pads repeatedly)
    pads = []
    n = 7
    t = np.round(np.cumsum(rng.uniform(0.8, 1.2, n)), 6)
    d = rng.standard_normal(n)
    for k in (1, 3, 6, 7, 10):
        st = make_storage(t, [d])
        st.pad(k)
        tt, cc = storage_table(st)
        pads.append({"pad": k, "time_in": list(map(float, t)), "data_in": list(map(float, d)),
                     "time_out": tt, "data_out": cc[0]})
    out["pad"] = pads

    # lowpassIIR on uniform power-of-two steps (no resampling). 13.7 Hz: the x87 long-double
    # 2*pi*fc differs from the double product by an ulp and changes tan(pi fc dt).
    iirs = []
    dt = 1.0 / 128.0
    for n, fc in ((64, 6.0), (64, 13.7), (64, 70.0), (4, 10.0), (5, 10.0), (200, 0.5)):
        t = np.arange(n) * dt
        d = np.sin(2 * np.pi * 3 * t) + 0.3 * rng.standard_normal(n)
        st = make_storage(t, [d])
        st.lowpassIIR(fc)
        tt, cc = storage_table(st)
        iirs.append({"cutoff": fc, "dt": dt, "time_in": list(map(float, t)),
                     "data_in": list(map(float, d)), "time_out": tt, "data_out": cc[0]})
    out["lowpass_iir"] = iirs

    # resample and lowpassIIR with non-uniform (1 ms rounded) times
    t = np.round(np.arange(40) / 60.0, 3)
    d1 = np.sin(3 * t) + 0.05 * rng.standard_normal(len(t))
    d2 = np.cos(5 * t)
    st = make_storage(t, [d1, d2])
    dt = st.getMinTimeStep()
    got_dt = st.resample(dt, 5)
    tt, cc = storage_table(st)
    out["resample"] = {"time_in": list(map(float, t)), "data_in": [list(map(float, d1)), list(map(float, d2))],
                       "dt_in": dt, "dt_out": got_dt, "degree": 5, "time_out": tt, "data_out": cc}
    st = make_storage(t, [d1, d2])
    st.lowpassIIR(4.0)
    tt, cc = storage_table(st)
    out["lowpass_iir_nonuniform"] = {"time_in": list(map(float, t)),
                                     "data_in": [list(map(float, d1)), list(map(float, d2))],
                                     "cutoff": 4.0, "time_out": tt, "data_out": cc}
    return out


def butterworth_cases():
    from scipy.signal import butter, filtfilt
    rng = np.random.default_rng(3)
    fs = 100.0
    t = np.arange(250) / fs
    x = np.sin(2 * np.pi * 1.5 * t) + 0.2 * rng.standard_normal(len(t)) + 0.5 * t
    cases = []
    for order, fc in ((2, 6.0), (4, 6.0), (3, 20.0)):
        b, a = butter(order, fc, fs=fs)
        y = filtfilt(b, a, x)
        cases.append({"order": order, "fs": fs, "cutoff": fc, "x": list(map(float, x)),
                      "y": list(map(float, y))})
    return {"cases": cases}


def walk1():
    ik = os.path.join(DATA, "reference", "subject01_gait2354", "subject01_walk1_ik.mot")
    model_file = os.path.join(DATA, "reference", "subject01_gait2354", "subject01_simbody.osim")
    grf = os.path.join(DATA, "subject01_gait2354", "subject01_walk1_grf.mot")
    model = osim.Model(model_file)
    model.initSystem()
    coords = model.getCoordinateSet()

    raw = osim.Storage(ik)
    labels = [raw.getColumnLabels().get(i) for i in range(1, raw.getColumnLabels().getSize())]
    rotational = []
    for name in labels:
        idx = coords.getIndex(name)
        rotational.append(idx >= 0 and coords.get(idx).getMotionType() == 1)  # 1 = Rotational

    def pipeline(cutoff, t0, t1):
        st = osim.Storage(ik)
        if cutoff >= 0:
            st.pad(st.getSize() // 2)
            st.lowpassIIR(cutoff)
        filtered_deg = storage_table(st)
        if st.isInDegrees():
            model.getSimbodyEngine().convertDegreesToRadians(st)
        splines = osim.GCVSplineSet(5, st)
        first, last = st.getFirstTime(), st.getLastTime()
        start = first if first > t0 else t0
        final = last if last < t1 else t1
        i0, i1 = st.findIndex(start), st.findIndex(final)
        times = [st.getStateVector(i).getTime() for i in range(i0, i1 + 1)]
        return st, splines, times, filtered_deg

    out = {"source": "OpenSim 4.6 classes on reference/subject01_gait2354/subject01_walk1_ik.mot "
                     "and subject01_gait2354/subject01_walk1_grf.mot; tools/signal_reference.py",
           "labels": labels, "rotational": rotational}
    raw_t, raw_c = storage_table(raw)
    out["n_raw_rows"] = len(raw_t)

    for key, cutoff in (("filtered", 6.0), ("unfiltered", -1.0)):
        st, splines, times, filtered_deg = pipeline(cutoff, 0.0, 2.5)
        proc_t, _ = storage_table(st)
        rows = list(range(0, len(times), 4)) + [len(times) - 1]
        res = {"cutoff": cutoff, "time_range": [0.0, 2.5], "times": times,
               "processed_time": proc_t, "sample_rows": rows}
        for kind, order in (("q", 0), ("qd", 1), ("qdd", 2)):
            res[kind] = [[splines.evaluate(c, order, times[r]) for r in rows]
                         for c in range(len(labels))]
        if cutoff >= 0:
            # the filtered (still degrees) column of pelvis_tilt and knee_angle_r, all rows
            res["filtered_degrees"] = {name: filtered_deg[1][labels.index(name)]
                                       for name in ("pelvis_tilt", "knee_angle_r", "pelvis_ty")}
        out[key] = res

    # default time range (-inf, inf) keeps the padded rows
    st, splines, times, _ = pipeline(6.0, -float("inf"), float("inf"))
    out["filtered_default_range"] = {"n_times": len(times), "first": times[0], "last": times[-1]}

    # External loads: ExternalForce's functions (GCVSpline degree 3, error variance 0)
    gst = osim.Storage(grf)
    glabels = [gst.getColumnLabels().get(i) for i in range(1, gst.getColumnLabels().getSize())]
    gsp = osim.GCVSplineSet(3, gst)
    eval_t = out["filtered"]["times"][::4] + [-0.01, 0.0, 1.23456, 2.5, 2.51]
    picks = ["ground_force_vy", "ground_force_px", "1_ground_force_vx", "1_ground_torque_y"]
    out["grf"] = {"labels": glabels, "t": eval_t,
                  "values": {name: [gsp.evaluate(glabels.index(name), 0, t) for t in eval_t]
                             for name in picks}}
    # Cross-check with a real ExternalForce connected to the model (getForceAtTime).
    try:
        ef = osim.ExternalForce(gst, "ground_force_v", "ground_force_p", "ground_torque_",
                                "calcn_r", "ground", "ground")
        ef.setName("right_check")
        m2 = osim.Model(model_file)
        m2.addForce(ef)
        m2.initSystem()
        out["grf"]["external_force_right"] = {
            "force": [[ef.getForceAtTime(t).get(i) for i in range(3)] for t in eval_t],
            "point": [[ef.getPointAtTime(t).get(i) for i in range(3)] for t in eval_t],
            "torque": [[ef.getTorqueAtTime(t).get(i) for i in range(3)] for t in eval_t],
        }
    except Exception as e:  # noqa: BLE001 - report and keep the spline-set reference
        print("ExternalForce cross-check skipped:", e, file=sys.stderr)
    return out


def dump(name, obj):
    os.makedirs(OUT, exist_ok=True)
    obj = {"generated_by": "tools/signal_reference.py with OpenSim " + osim.__version__
           + ", numpy " + np.__version__, **obj}
    path = os.path.join(OUT, name)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, separators=(",", ":"))
        f.write("\n")
    os.replace(tmp, path)
    print("wrote", path, os.path.getsize(path), "bytes")


def main():
    osim.Logger.setLevelString("error")
    dump("gcv_synthetic.json", gcv_synthetic())
    dump("storage_synthetic.json", storage_synthetic())
    dump("butterworth.json", butterworth_cases())
    if os.path.isdir(DATA):
        dump("walk1_pipeline.json", walk1())
    else:
        print("no shared data at", DATA, "- walk1_pipeline.json not written", file=sys.stderr)


if __name__ == "__main__":
    main()
