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


def test_usage_mistakes_print_one_line_and_return_2(capsys):
    assert main(["info", "--bogus", "x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: No such option: --bogus (see 'evstereo info --help')"]
    assert main(["demo", "--seed", "abc"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: Invalid value for '--seed'") and "\n" not in err


def test_a_library_error_prints_its_message_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("hello\n")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err and "line 1" in err
