"""The synthetic walker: renders a MotionSequence into a sequence folder with ground truth.

It deliberately does not draw the tracker's model (DESIGN.md §6): its own rounded,
tapered, shaded limbs, clothes, hair, random proportions, a cluttered background, a
shadow, sensor noise, blur and video compression.
"""

LOOKS = ("colour", "gray", "dark_on_light", "light_on_dark", "matched", "low_contrast",
         "low_sun", "arms", "hats", "creases")
"""Appearance classes of ``synth --look`` (drawn by :mod:`.looks`); here so that the
command line can list them without importing the renderer."""
