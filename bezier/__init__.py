"""bezier: the paper's fast trajectory generation with Bezier curves (initial plans)."""
