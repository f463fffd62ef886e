"""Protocols on top of the kernel: the thesis' simulation studies, stimuli, statistics, reports.

- :mod:`studies.social_momentum`: the simulation study of section 5.3.1 (Table 5.1,
  Figures 5.5 and 5.6), ``run_study`` and ``format_report``.
- :mod:`studies.plots`: the study's figures (matplotlib, Agg backend).

Modules are imported on demand (``from studies.social_momentum import run_study``) so that
importing the package stays cheap.
"""
