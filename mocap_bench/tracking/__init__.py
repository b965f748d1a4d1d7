"""The tracker (paper §3): per-limb CONDENSATION with motion-model dynamics."""
