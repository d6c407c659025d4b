"""`om-flexarm --help` and every subcommand's --help show examples."""
import pytest

from om_flexarm.cli import build_parser, main

SUBCOMMANDS = ["simulate", "case-reference", "optimize", "table1", "plot", "animate", "sweep"]


def test_every_subcommand_is_listed_and_covered():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert sorted(sub.choices) == sorted(SUBCOMMANDS)


@pytest.mark.parametrize("argv", [[]] + [[c] for c in SUBCOMMANDS])
def test_help_has_examples(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv + ["--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "examples:" in out
    assert f"om-flexarm {argv[0] if argv else 'optimize'} " in out
