"""Resume: policies are rebuilt identically and the session goes on where it stopped."""

from __future__ import annotations

import itertools

import pytest

from bibr_tui.records.store import SessionStore
from bibr_tui.study.game import ResumeError
from bibr_tui.study.protocol import load_protocol
from bibr_tui.study.run import StudyRun
from bibr_tui.study.simulate import NoiseModel, noisy_demonstration
from builders import play_until
from helpers import make_app


def states(world, n=5000):
    """Joint states to compare policies on: every one in the cells model, a seeded sample of the
    pixel world's millions."""
    import random

    if not world.pixels:
        return [(a, b) for a, b in itertools.product(world.all_positions(), repeat=2) if a != b]
    rng = random.Random(0)
    pos = world.all_positions()
    out = []
    while len(out) < n:
        a, b = rng.choice(pos), rng.choice(pos)
        if not world.overlap(a, b):
            out.append((a, b))
    return out


NO_EARLY_STOP = """
name = "no-early-stop"
conditions = ["bibr", "joint"]
[defaults]
stop_on_success = false
[[games]]
label = "practice"
map = "practice"
practice = true
max_rounds = 1
[[games]]
label = "symmetric"
map = "symmetric"
"""


def test_resume_rebuilds_identical_policies_and_continues_at_the_next_demonstration(data_dir, tmp_path):
    store = SessionStore(data_dir)
    (tmp_path / "p.toml").write_text(NO_EARLY_STOP)
    run = StudyRun.new(load_protocol(str(tmp_path / "p.toml")), store, participant_id="r1", seed=21, condition="bibr")
    game = play_until(run, 5 + 5 + 5 + 3)  # practice (1 round), two rounds of game 2, 3 demos of round 3
    assert game.index == 2 and game.current_round.index == 3 and len(game.current_round.complete) == 3
    run.close()  # the interruption: the process that held the session lets go of it

    again = StudyRun.resume(store, run.session.session_id)
    g2 = again.current_game
    assert (g2.index, g2.current_round.index, g2.demonstrations_needed) == (2, 3, 2)
    assert g2.controllers() == game.controllers() == ("human", "policy")
    for old, new in zip(game.policies, g2.policies):
        assert old is not None and new is not None
        s = states(game.world)
        assert old.predict_many(s) == new.predict_many(s)
    # and it carries on: two more demonstrations finish the round, then the game goes on
    for k in range(2):
        g2.add_demonstration(noisy_demonstration(g2, 100 + k, NoiseModel()))
    g2.learn()
    again.save()
    again.close()
    assert StudyRun.resume(store, run.session.session_id).current_game.rounds[2].rollout is not None


def test_a_finished_session_is_not_resumed(data_dir):
    store = SessionStore(data_dir)
    run = StudyRun.new(load_protocol("factorial"), store, participant_id="r2", seed=1, condition="joint")
    run.finish()
    with pytest.raises(ResumeError, match="finished"):
        StudyRun.resume(store, run.session.session_id)


def test_a_record_whose_rollout_does_not_replay_is_refused(data_dir):
    import json

    store = SessionStore(data_dir)
    run = StudyRun.new(load_protocol("factorial"), store, participant_id="r3", seed=2, condition="joint")
    play_until(run, 6)
    run.close()
    path = run.path
    rec = json.loads(path.read_text())
    ro = rec["games"][0]["rounds"][0]["rollout"]
    ro["ticks"][0]["actions"][0] = "up" if ro["ticks"][0]["actions"][0] != "up" else "down"
    path.write_text(json.dumps(rec))
    with pytest.raises(ResumeError, match="roll out differently"):
        StudyRun.resume(store, run.session.session_id)


def play_past_the_practice(run, demos: int) -> None:
    """Noisy demonstrations (learning when a round is full, saved) until the game after the practice has
    ``demos`` (the practice has one round or two: the factorial's ends on success)."""
    from bibr_tui.study.simulate import NoiseModel, noisy_demonstration

    game, n = run.next_game(), 0
    while not (game.index == 2 and len(game.current_round.demonstrations) == demos):
        if game.over:
            game = run.next_game()
            continue
        if game.demonstrations_needed == 0:
            game.learn()
        else:
            game.add_demonstration(noisy_demonstration(game, n, NoiseModel(timing_sd_ms=40.0, reaction_ms=300.0)))
            n += 1
        run.save()


async def test_the_app_resumes_at_the_first_unfinished_demonstration(data_dir):
    import json

    from bibr_tui.ui.screens.modals import CardScreen
    from bibr_tui.ui.screens.welcome import WelcomeScreen
    from ui_driver import game_screen, play_demonstration

    store = SessionStore(data_dir)
    run = StudyRun.new(load_protocol("factorial"), store, participant_id="r4", seed=8, condition="joint")
    play_past_the_practice(run, 2)  # practice done (one or two rounds), two demonstrations of game 2
    run.close()
    sid = run.session.session_id

    app = make_app(protocol=load_protocol("factorial"), data_dir=data_dir)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        assert isinstance(app.screen, WelcomeScreen)
        opts = app.screen.query_one("#unfinished")
        assert opts.option_count == 1 and opts.get_option_at_index(0).id == sid
        opts.highlighted = 0
        await pilot.click("#resume")
        await pilot.pause()
        assert isinstance(app.screen, CardScreen), "a card says where the session goes on"
        await pilot.press("enter")
        await pilot.pause()
        screen = game_screen(app)
        assert screen.phase == "ready", (screen.phase, app.screen_stack, screen.game.demonstrations_needed, len(screen.game.current_round.demonstrations))
        assert screen.game.index == 2 and screen.game.demonstrations_needed == 3
        await play_demonstration(pilot, app, seed=3)
        assert screen.game.demonstrations_needed == 2
    rec = json.loads(store.path_for(sid).read_text())
    assert len(rec["games"][1]["rounds"][0]["demonstrations"]) == 3
