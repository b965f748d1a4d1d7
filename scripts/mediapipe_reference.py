#!/usr/bin/env python
"""An independent 2D reference for real video: MediaPipe Pose keypoints in our joints2d layout.

NOT a dependency of mocap-bench: run it in a scratch virtual environment,

    python3.11 -m venv /tmp/mpvenv
    /tmp/mpvenv/bin/pip install mediapipe==0.10.21 numpy==1.26.4 opencv-python-headless==4.10.0.84
    /tmp/mpvenv/bin/python scripts/mediapipe_reference.py VIDEO OUT.csv [--around TRACK_DIR]

On a whole frame with two people MediaPipe picks one of them (on the shipped clip: the
man on the box, not the walker).  ``--around TRACK_DIR`` runs it on a square crop of 1.4
body heights centred on the tracked walker (the track's summary.json and joints2d.csv
give only where to look; the pose inside is MediaPipe's own).

It writes ``frame`` and the 17 keypoints of DESIGN.md §2 (head = nose, neck = mid-shoulder,
pelvis = mid-hip, toe = MediaPipe's foot index) plus both heels, from the legacy
``mp.solutions.pose.Pose`` (model complexity 1, video mode).  The output for the shipped
clip is committed as docs/reference/sports2d_mediapipe_joints2d.csv, so that
``scripts/real_video_check.py`` runs without MediaPipe.  MediaPipe itself swaps the legs
now and then: it is a reference to check against, not ground truth.
"""
import sys, csv
import cv2, numpy as np
import mediapipe as mp
video, out = sys.argv[1], sys.argv[2]
around = sys.argv[sys.argv.index("--around") + 1] if "--around" in sys.argv else None
centres, side = {}, None
if around:
    import json
    summ = json.load(open(f"{around}/summary.json"))
    side = int(1.4 * summ["body_height_px"])
    with open(f"{around}/joints2d.csv") as fh:
        rd = csv.reader(fh)
        hd = next(rd)
        xi, yi = hd.index("pelvis_x"), hd.index("pelvis_y")
        hy = hd.index("head_y")
        for r in rd:
            if r[xi]:
                centres[int(r[0])] = (float(r[xi]), 0.5 * (float(r[yi]) + float(r[hy])) + 0.15 * side)
names = ["head","neck","pelvis","l_shoulder","l_elbow","l_wrist","r_shoulder","r_elbow","r_wrist",
         "l_hip","l_knee","l_ankle","l_toe","r_hip","r_knee","r_ankle","r_toe"]
L = mp.solutions.pose.PoseLandmark
cap = cv2.VideoCapture(video)
pose = mp.solutions.pose.Pose(static_image_mode=False, model_complexity=1)
rows = []
i = 0
while True:
    ok, f = cap.read()
    if not ok: break
    ox = oy = 0
    if around:
        if i not in centres:
            rows.append([i] + [""] * 38)
            i += 1
            continue
        cx, cy = centres[i]
        ox = int(np.clip(cx - side / 2, 0, f.shape[1] - side))
        oy = int(np.clip(cy - side / 2, 0, f.shape[0] - side))
        f = f[oy:oy + side, ox:ox + side]
    h, w = f.shape[:2]
    r = pose.process(cv2.cvtColor(f, cv2.COLOR_BGR2RGB))
    row = [i] + [""] * 34
    if r.pose_landmarks:
        lm = r.pose_landmarks.landmark
        P = lambda k: np.array([lm[k].x * w + ox, lm[k].y * h + oy])
        pts = {}
        for s, S in (("l", "LEFT"), ("r", "RIGHT")):
            pts[f"{s}_shoulder"] = P(getattr(L, f"{S}_SHOULDER")); pts[f"{s}_elbow"] = P(getattr(L, f"{S}_ELBOW"))
            pts[f"{s}_wrist"] = P(getattr(L, f"{S}_WRIST")); pts[f"{s}_hip"] = P(getattr(L, f"{S}_HIP"))
            pts[f"{s}_knee"] = P(getattr(L, f"{S}_KNEE")); pts[f"{s}_ankle"] = P(getattr(L, f"{S}_ANKLE"))
            pts[f"{s}_toe"] = P(getattr(L, f"{S}_FOOT_INDEX")); pts[f"{s}_heel"] = P(getattr(L, f"{S}_HEEL"))
        pts["head"] = P(L.NOSE); pts["neck"] = 0.5 * (pts["l_shoulder"] + pts["r_shoulder"])
        pts["pelvis"] = 0.5 * (pts["l_hip"] + pts["r_hip"])
        row = [i] + [f"{v:.2f}" for n in names for v in pts[n]]
        row += [f"{v:.2f}" for s in "lr" for v in pts[f"{s}_heel"]]
    else:
        row += ["", "", "", ""]
    rows.append(row)
    i += 1
with open(out, "w", newline="") as fh:
    wr = csv.writer(fh)
    wr.writerow(["frame"] + [f"{n}_{c}" for n in names for c in "xy"] + ["l_heel_x","l_heel_y","r_heel_x","r_heel_y"])
    wr.writerows(rows)
print("frames", i)
