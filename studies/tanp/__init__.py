"""The simulation studies of thesis chapter 7: HTTG, CHOMP and TANP.

- :func:`run_httg_study` (``socnav bench httg``): Table 7.1, HTTG generating every topology of
  random challenging scenes of 2-5 agents;
- :func:`run_httg_chomp_study` (``socnav bench httg-chomp``): Table 7.2, HTTG against a numpy
  CHOMP (:mod:`planners.chomp`) on 500 random 2-agent passing-side problems;
- :func:`run_tanp_study` (``socnav bench tanp``): Fig. 7.6, TANP against ORCA on the same 200
  random scenes for 2-4 agents under three conditions, with paired t-tests.

Modules: :mod:`.protocol` (constants, the thesis' numbers, seeds, scene generators),
:mod:`.runners` (the three studies), :mod:`.records` (typed results, ``to_dict`` ->
``results.json``), :mod:`.report` (printed reports and findings), :mod:`.figures` (PNG).
"""

from __future__ import annotations

from studies.tanp.protocol import StudyError
from studies.tanp.report import format_chomp_report, format_httg_report, format_tanp_report
from studies.tanp.runners import run_httg_chomp_study, run_httg_study, run_tanp_study

__all__ = ["StudyError", "run_httg_study", "run_httg_chomp_study", "run_tanp_study",
           "format_httg_report", "format_chomp_report", "format_tanp_report"]
