"""The synthetic walker: renders a MotionSequence into a sequence folder with ground truth.

It deliberately does not draw the tracker's model (DESIGN.md §6): its own rounded,
tapered, shaded limbs, clothes, hair, random proportions, a cluttered background, a
shadow, sensor noise, blur and video compression.
"""
