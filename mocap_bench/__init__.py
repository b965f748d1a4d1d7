"""mocap-bench: markerless monocular gait capture after Ning, Wang, Hu & Tan.

From a monocular video of a person walking parallel to the image plane, recover the
12-DoF posture ``P = (x, y, q1..q10)`` per frame, the angular velocities, and a 3D cone
avatar.  See ``DESIGN.md`` (shipped in the repository root) for the contracts.
"""

__version__ = "0.1.0"
