"""Two-phase reconfiguration of Sect. 5-6: phase 1, rectangular cycles, the plan."""
