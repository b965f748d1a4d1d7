"""Put issue 18's six one-line bugs into the code one at a time and run the test meant to
catch each (issue 18, "the six bugs in the table each caught by at least one test").

Run from a scratch checkout, never the one you work in: each bug is written into the
source, its tests run, and the file put back (``git checkout -- FILE``)::

    git worktree add /tmp/bugs HEAD && cd /tmp/bugs && python scripts/hand_bugs.py

Prints one line per bug: the test's outcome with the bug in (FAILED is what we want) and
without it (passed). A bug whose text is no longer in the source is reported as such, so
a refactor cannot make this script pass silently.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BUGS = [
    ("the avatar's left and right limbs swapped sides", "mocap_bench/avatar.py",
     'for s, x in (("l", 1.0), ("r", -1.0)):', 'for s, x in (("l", -1.0), ("r", 1.0)):',
     ["tests/test_export.py::test_glb_forward_kinematics_give_the_angles_back"]),
    ("every glTF joint rotation with the opposite sign", "mocap_bench/io/gltf.py",
     "q = quat_x(joint_rotation_deg(m, s))", "q = quat_x(-joint_rotation_deg(m, s))",
     ["tests/test_export.py::test_glb_forward_kinematics_give_the_angles_back"]),
    ("posture.csv velocities in degrees per frame", "mocap_bench/io/track_writer.py",
     "velocities(post[:, 2:], self.fps, time_s=times if timed else None)",
     "velocities(post[:, 2:], 1.0, time_s=None)",
     ["tests/test_tracker.py::test_written_velocities_are_degrees_per_second"]),
    ("never re-initialize after a failure", "mocap_bench/tracking/tracker.py",
     "elif failed and not self.st.no_recovery:", "elif False and failed and not self.st.no_recovery:",
     ["tests/test_tracker.py::test_a_forced_failure_is_recovered"]),
    ("the eval table printing legs as arms and back", "mocap_bench/evaluate.py",
     "return EvalResult(per, float(err[:, LEG].mean()), float(err[:, ARM].mean()),",
     "return EvalResult(per, float(err[:, ARM].mean()), float(err[:, LEG].mean()),",
     ["tests/test_tracker.py::test_evaluate_against_a_second_computation"]),
    ("the 2D keypoint error from x only", "mocap_bench/evaluate.py",
     "d = np.linalg.norm(g - e, axis=-1).mean(axis=1)",
     "d = np.abs((g - e)[..., 0]).mean(axis=1)",
     ["tests/test_tracker.py::test_evaluate_against_a_second_computation"]),
]


def run(tests: list[str]) -> str:
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
                       capture_output=True, text=True)
    return "passed" if p.returncode == 0 else "FAILED"


def main() -> int:
    ok = True
    for what, path, old, new, tests in BUGS:
        f = Path(path)
        src = f.read_text()
        if src.count(old) != 1:
            print(f"{what}: the line {old!r} is not in {path} once; update this script")
            ok = False
            continue
        try:
            f.write_text(src.replace(old, new))
            with_bug = run(tests)
        finally:
            f.write_text(src)
        without = run(tests)
        print(f"{what} ({path}): {' '.join(tests)} -- with the bug {with_bug}, without it {without}")
        ok &= with_bug == "FAILED" and without == "passed"
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
