"""The demo study's consent and debrief: neutral text that says it is a demo.

The defaults of :mod:`server.study_texts` are templates with ``[[FILL IN: ...]]`` for a real
study; the demo opens by itself on first run, so it must not show participants placeholders.
"""

from __future__ import annotations

from server.study_texts import withdrawal_sentence

__all__ = ["DEMO_CONSENT", "DEMO_DEBRIEF", "DEMO_TEXTS"]

DEMO_CONSENT = f"""\
## This is a demo

This page is the demonstration study of *socnav*, a research tool for online studies of how
people read the motion of moving agents. It is not a real study: nobody is paid, and no one
uses your answers for research.

**What you do.** You watch short, silent top-view videos of agents crossing a circular room
and predict, as quickly as you can, on which side one agent will pass another. It takes a
few minutes. The videos show moving discs; they do not flash.

**What is recorded.** Your answers, how long each answer took, playback statistics of the
videos, your browser window's size and a coarse type of browser and device, on the server
that shows you this page. No name, address or IP address is recorded.

**Withdrawing.** You may stop at any time, with the *Withdraw from the study* link at the
bottom of every page. {withdrawal_sentence("delete")}

Do you want to try the demo?
"""

DEMO_DEBRIEF = """\
## Thank you for trying the demo!

A real study made with this tool compares how quickly people can read the intent of agents
moving with different degrees of entanglement: the passing side of more entangled motions is
expected to take longer to predict. This demo stores your answers only on the server that
runs it; a researcher running a real study writes their own texts here.
"""

#: The demo's texts as :func:`server.crud.create_study` takes them (its instructions are the
#: default, which contains no placeholder).
DEMO_TEXTS: dict[str, str] = {"consent_md": DEMO_CONSENT, "debrief_md": DEMO_DEBRIEF}
