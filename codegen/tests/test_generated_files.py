"""The shared write-or-check command line (`generated_files`)."""

from pathlib import Path

from ballbot_codegen import generated_files

REL = Path("out/a.txt")


def run(tmp_path, text, *args):
    return generated_files.main("doc", lambda: [(REL, text)], root=tmp_path, name="gen", regenerate="gen",
                                argv=list(args))


def test_writes_a_missing_file_and_its_folder(tmp_path, capsys):
    assert run(tmp_path, "one\n") == 0
    assert (tmp_path / REL).read_text() == "one\n"
    assert "wrote" in capsys.readouterr().out


def test_check_passes_on_an_identical_file(tmp_path, capsys):
    run(tmp_path, "one\n")
    assert run(tmp_path, "one\n", "--check") == 0
    assert "up to date" in capsys.readouterr().out


def test_check_fails_on_a_difference_and_writes_nothing(tmp_path, capsys):
    run(tmp_path, "one\n")
    assert run(tmp_path, "two\n", "--check") == 1
    assert (tmp_path / REL).read_text() == "one\n"
    err = capsys.readouterr().err
    assert "-one" in err and "+two" in err and "run gen to regenerate" in err


def test_check_fails_on_a_missing_file(tmp_path):
    assert run(tmp_path, "", "--check") == 1
    assert not (tmp_path / REL).exists()


def test_byte_exact_a_trailing_newline_is_a_difference(tmp_path):
    run(tmp_path, "one")
    assert run(tmp_path, "one\n", "--check") == 1


def test_each_file_is_reported_as_it_is_made(tmp_path, capsys):
    """Progress: a lazy generator's first file is reported before the second is made."""
    seen = []

    def files():
        yield Path("a"), "a"
        seen.append(capsys.readouterr().out)
        yield Path("b"), "b"

    assert generated_files.main("doc", files, root=tmp_path, name="gen", regenerate="gen", argv=[]) == 0
    assert "wrote        a" in seen[0]
