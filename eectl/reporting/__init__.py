"""Presentation: the report (page, figures, typeset math, reproduction) and the terminal's tables."""
