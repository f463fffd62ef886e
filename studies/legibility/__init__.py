"""The legibility user study of thesis section 5.3.2 (Figures 5.7 and 5.8).

- :mod:`studies.legibility.stimuli`: candidate scenes, query pairs, the passing-side convention
  (:data:`~studies.legibility.stimuli.PASSING_SIDE_CONVENTION`), ``design_stimulus_set``.
- :mod:`studies.legibility.render`: H.264 MP4 videos of stimuli (PyAV), cached by content key.
- :mod:`studies.legibility.observer`: a model observer for synthetic participants.
- :mod:`studies.legibility.analysis`: the Figure 5.8 analysis of response rows.

Submodules are imported on demand (``from studies.legibility.render import render_stimulus``)
so importing the package stays cheap.
"""
