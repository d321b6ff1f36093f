"""Shape functions and shape-based compliant control (paper sections III to V); see issue 3."""
