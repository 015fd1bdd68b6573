"""Maps of 3 or 4 blocks are taught by groups (method ibr, issue 26); a game of bibr or joint on one is
refused by every command that starts games in one line, exit 2, before anything starts or is written."""

from __future__ import annotations

import pytest

from bibr_tui.cli import main


@pytest.mark.parametrize("argv", [
    ["play", "trio-doorway", "--method", "bibr"],
    ["play", "quad-doorway", "--method", "joint"],
    ["play", "trio-cells", "--motion", "cells", "--method", "bibr"],
], ids=["play-3", "play-4-joint", "play-cells"])
def test_a_game_on_a_map_of_more_than_two_blocks_is_refused_in_one_line(argv, capsys, data_dir):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a game of 2 blocks (3 or 4 blocks are taught by groups" in err[0], err
    assert not data_dir.exists() or not any(data_dir.rglob("*.json"))


def test_play_teaches_a_map_of_three_or_four_blocks_by_groups(monkeypatch, data_dir):
    """``play MAP`` on 3-4 blocks is method ibr (group size 1 unless --group-size or --condition ibr-k2
    says 2): the protocol handed to the app, checked without starting it."""
    from bibr_tui.cli import play as cli_play

    seen = []
    monkeypatch.setattr(cli_play, "run_app", lambda config: seen.append(config) or 0)
    for argv, k in ((["play", "quad-doorway"], 1), (["play", "quad-doorway", "--group-size", "2"], 2),
                    (["play", "trio-doorway", "--condition", "ibr-k2"], 2),
                    (["play", "trio-doorway", "--method", "ibr", "--group-size", "1"], 1)):
        assert main([*argv, "--data-dir", str(data_dir)]) == 0
        (spec,) = seen[-1].protocol.games
        assert (spec.method, spec.settings.group_size, seen[-1].protocol.conditions) == ("ibr", k, (f"ibr-k{k}",))
    assert main(["play", "symmetric", "--group-size", "2", "--data-dir", str(data_dir)]) == 2


def test_simulate_refuses_a_protocol_with_a_four_block_game(tmp_path, capsys, data_dir):
    proto = tmp_path / "multi.toml"
    proto.write_text('name = "multi"\nconditions = ["bibr", "joint"]\n\n[[games]]\nlabel = "four"\n'
                     'map = "quad-doorway"\n')
    assert main(["simulate", "--participants", "1", "--seed", "1", "--protocol", str(proto),
                 "--data-dir", str(data_dir)]) == 2
    assert "method bibr is for maps of 2 blocks, not 4" in capsys.readouterr().err
    assert not any(data_dir.rglob("*.json"))


def test_an_unknown_theme_is_refused_before_the_data_dir_is_made(tmp_path, capsys):
    """A newcomer's run: `study --theme bogus --data-dir X` exited 2 but had made X/sessions already."""
    data = tmp_path / "new-data-dir"
    assert main(["study", "--theme", "bogus", "--data-dir", str(data)]) == 2
    assert "unknown theme 'bogus'" in capsys.readouterr().err
    assert not data.exists()


def test_the_resume_command_names_the_theme_it_was_started_in(tmp_path):
    from types import SimpleNamespace

    from bibr_tui.cli.session import resume_command

    study = SimpleNamespace(session=SimpleNamespace(session_id="p-1_x"), store=SimpleNamespace(data_dir=tmp_path / "d d"))
    assert resume_command(study) == f"bibr-tui study --resume p-1_x --data-dir '{tmp_path / 'd d'}'"
    assert resume_command(study, "ansi-dark").endswith("--data-dir '" + str(tmp_path / "d d") + "' --theme ansi-dark")


def test_report_of_a_missing_data_dir_says_so_once(tmp_path, capsys):
    assert main(["report", "--data-dir", str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"bibr-tui: error: no data dir {tmp_path / 'nope'}"]


def test_report_of_only_simulated_sessions_says_how_to_include_them(tmp_path, capsys):
    from builders import simulated_sessions

    simulated_sessions(tmp_path, "cells", seed=3)
    assert main(["report", "--data-dir", str(tmp_path / "cells-bibr"), "--motion", "cells"]) == 0
    out = capsys.readouterr().out
    assert "Every session read is simulated: add --include-simulated to report the 1." in out
    assert main(["report", "--data-dir", str(tmp_path / "cells-bibr"), "--motion", "cells", "--include-simulated"]) == 0
    assert "add --include-simulated" not in capsys.readouterr().out
