"""Image evidence: background, silhouette, the walker's blob, edges, and the PEF (paper §3.3)."""
