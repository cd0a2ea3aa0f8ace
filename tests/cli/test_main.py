from evstereo import __version__
from evstereo.cli import main


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"evstereo {__version__}"


def test_help_lists_commands(capsys):
    assert main(["--help"]) == 0
    assert "--version" in capsys.readouterr().out


def test_unknown_command_is_a_usage_error():
    assert main(["no-such-command"]) == 2
