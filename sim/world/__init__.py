"""The worlds' descriptions and what measures them: the robots, the peg boards, the solids, the
ground truth and progress."""
