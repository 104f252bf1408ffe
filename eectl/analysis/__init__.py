"""The analysis: linearization (7), forms, STLC and Brockett, accessibility and the verdicts."""
