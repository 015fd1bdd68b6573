"""``bibr-tui report``: the paper's tables and figures from the session files.

Definitions (docs/report.md sets each beside the paper's wording):

- which sessions: finished ones (``finished_at`` set), not simulated unless asked,
  not ``play``, of one motion model; practice games are left out. Everything left
  out is counted. *Within* sessions (condition ``within``, Experiment 1, the pilot) feed
  Table I; *between* sessions (condition ``bibr`` or ``joint``, Experiment 2, the
  factorial) feed Fig. 3–7.
- an episode's steps / turns / bumps: the mean over the agents the person drove
  (demonstrations: the demonstrated agent(s); rollouts: both agents); Table I's bumps as the games
  counted them (per tick or per hit) when all count alike, per hit for all when they mix (the games
  counted per tick recounted from their per-tick flags), and the report says which;
- the paper's ± throughout: 1.96 × SEM, SEM = sample standard deviation (ddof 1) / √n;
  a success percentage's ± is the binomial 1.96 × √(p (1 − p) / n) (Table I's
  success column reproduces exactly), shown with its 95 % Wilson interval; Fig. 6: the 95 % t-interval;
- beside each pooled figure the participant level (:mod:`.levels`: each participant's mean first, then
  the methods compared; Table I also by a mixed model with random intercepts of participant and
  participant × method), and
  every p with its Holm-adjusted value, within its family: the paper's claim, pooled, participant level (:mod:`.family`);
- Fig. 3: a subject's game succeeds *after the first full round* when a rollout
  of round ≤ 1 (joint) or ≤ 2 (BIBR: both agents taught once) succeeded, and
  *by the last round* when any of its rollouts succeeded; Fisher's exact test;
- Fig. 4/5: steps / turns of each succeeding game's last successful rollout;
  Welch's t-test; Fig. 6: survey difficulty; Mann–Whitney U;
- Fig. 7: coverage = the share of the allowable positions of one block (the
  motion model's positions: pixel positions or cells, ``World.all_positions``)
  visited by the demonstrated block(s) of the complete demonstrations (never the
  block the computer drives in BIBR), pooled over the subjects of a map × method;
  the heat map draws the same counts, summed per map cell;
- demonstration time: a demonstration's active time is its last tick's ``t_ms``
  (from the first movement key to the last move; ticks × tick_ms when no tick was
  late), per demonstration, per round, to the first full round and per game.

The modules, in the order the data goes through them:

- :mod:`.select`: what of a session is used, and what is counted as left out;
- :mod:`.compute`: one session's contribution, worked out whole (:class:`~.compute.SessionFigures`);
  :mod:`.geometry`: coverage's allowable positions; :mod:`.stats`: the summaries and the tests;
  :mod:`.levels`: the participant level; :mod:`.family`: Holm's adjustment over the report's tests;
- :mod:`.sums`: the running sums over the sessions; :mod:`.build`: :func:`build_from_dirs` reads
  the data dirs one file at a time (memory: one record) into a :class:`~.build.ReportBuilder`,
  whose ``result()`` is a :class:`~.results.Report` of frozen, typed results (:mod:`.results`);
- :mod:`.paper`: :func:`paper_rows`, the paper's figures beside the same figures of a report;
- :mod:`.render`: :func:`to_json`, :func:`paper_csv` and :func:`print_text`, from the typed report
  (:mod:`.tables`: the text's tables, a figure a row so that they read at 80 columns);
  :mod:`.tidy`: :func:`write_episode_csv`, the tidy episode rows of ``--format csv``.
"""

from __future__ import annotations

from bibr_tui.report.build import ReportBuilder, build_from_dirs
from bibr_tui.report.paper import PaperRow, paper_figures, paper_rows
from bibr_tui.report.render import paper_csv, print_text, report_json, to_json
from bibr_tui.report.results import Report
from bibr_tui.report.tidy import write_episode_csv

__all__ = ["PaperRow", "Report", "ReportBuilder", "build_from_dirs", "paper_csv", "paper_figures", "paper_rows",
           "print_text", "report_json", "to_json", "write_episode_csv"]
