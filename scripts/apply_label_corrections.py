#!/usr/bin/env python
"""Enter keypoint corrections into a labelling through the labeller's page.

    python scripts/apply_label_corrections.py VIDEO LABEL_DIR CORRECTIONS.json

``CORRECTIONS.json`` maps a labelled frame to ``{joint: [x, y]}`` (video pixels), as read
off zoomed crops of the frame.  The script serves ``mocap-bench label VIDEO --out
LABEL_DIR`` on 127.0.0.1, opens the page in headless Chromium (Debian's
``/usr/bin/chromium``), steps through the labelled frames with **next**, and for each
correction picks the joint in the **joint** dropdown and types x and y into the page's
fields (what a user does without a mouse), then clicks **Save**: meta.json counts the
joints moved, as it does for drags.  Prints each move and the saved count.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
from conftest import chromium, serve_and_wait, until  # noqa: E402
import numpy as np  # noqa: E402

from mocap_bench.io.tables import read_joints_csv  # noqa: E402
from mocap_bench.labels import is_labelling  # noqa: E402
from mocap_bench.pose import KP  # noqa: E402


def main() -> int:
    if len(sys.argv) != 4:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    video, out = sys.argv[1], Path(sys.argv[2])
    if not is_labelling(out):
        print(f"apply_label_corrections: error: {out}: not a labelling folder", file=sys.stderr)
        return 2
    try:
        corr = json.loads(Path(sys.argv[3]).read_text())
        assert isinstance(corr, dict)
        for moves in corr.values():
            for joint, (x, y) in moves.items():
                assert joint in KP and np.isfinite([x, y]).all()
    except (OSError, ValueError, TypeError, AssertionError, AttributeError):
        print(f"apply_label_corrections: error: {sys.argv[3]}: not a JSON object "
              "{frame: {joint: [x, y]}} of keypoint names", file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    frames = json.loads((out / "meta.json").read_text())["frames"]
    lf, lk = read_joints_csv(out / "gt_joints2d.csv")   # where each joint is now
    now = {int(f): k.copy() for f, k in zip(lf, lk)}
    p, url = serve_and_wait(["label", video, "--out", out, "--port", "0", "--seconds", "900"],
                            "label")
    if not url:
        print("the labeller printed no URL", file=sys.stderr)
        return 1
    try:
        with sync_playwright() as pw:
            b = chromium(pw, "/usr/bin/chromium")
            pg = b.new_page(viewport={"width": 1000, "height": 700})
            pg.goto(url)
            pg.wait_for_timeout(4000)
            shown = lambda: int(float(pg.get_by_label("frame", exact=True).input_value()))  # noqa: E731
            for i, f in enumerate(frames):
                if i:
                    pg.get_by_role("button", name="next", exact=True).click()
                assert until(pg, lambda: shown() == f, 30), (shown(), f)
                for joint, (x, y) in corr.get(str(f), {}).items():
                    pg.get_by_role("combobox", name="joint").click()
                    pg.get_by_role("option", name=joint, exact=True).click()
                    # the fields show the picked joint before anything is typed
                    cur = now[f][KP[joint]]
                    fields = lambda: (float(pg.get_by_label("x", exact=True).input_value()),  # noqa: E731
                                      float(pg.get_by_label("y", exact=True).input_value()))
                    assert until(pg, lambda: abs(fields()[0] - cur[0]) < 0.11
                                 and abs(fields()[1] - cur[1]) < 0.11, 30), (f, joint, fields(), cur)
                    for name, v in (("x", x), ("y", y)):
                        box = pg.get_by_label(name, exact=True)
                        for _ in range(3):   # typed again if an update raced it
                            box.fill(f"{v:.1f}")
                            box.press("Enter")
                            if until(pg, lambda: abs(float(box.input_value()) - v) < 0.06, 10):
                                break
                        pg.wait_for_timeout(300)
                    assert until(pg, lambda: abs(fields()[0] - x) < 0.06
                                 and abs(fields()[1] - y) < 0.06, 20), (f, joint, fields())
                    now[f][KP[joint]] = (x, y)
                    print(f"frame {f}: {joint} -> ({x:.1f}, {y:.1f})")
            pg.get_by_role("button", name="Save", exact=True).click()
            n = sum(len(v) for v in corr.values())
            ok = until(pg, lambda: json.loads((out / "meta.json").read_text())["corrections"] >= n, 30)
            pg.screenshot(path=str(out.parent / f"{out.name}_page.png"))
            b.close()
        meta = json.loads((out / "meta.json").read_text())
        print(f"saved: {meta['corrections']} joints moved in {meta['frames_corrected']} frames"
              + ("" if ok else " (fewer than asked)"))
        return 0 if ok else 1
    finally:
        p.terminate()
        p.wait(timeout=20)


if __name__ == "__main__":
    sys.exit(main())
