"""gutopt-robotarium: bad arguments exit 2 with a message naming the argument."""

from __future__ import annotations

import pytest

from gutopt.robotarium import cli


@pytest.mark.parametrize(
    "args, message",
    [
        (["export", "--pursuers", "0"], "--pursuers"),
        (["export", "--pursuers", "20"], "--pursuers"),
        (["export", "--pursuers", "4", "--initial", "paper"], "--initial"),
        (["export", "--ratio", "2.0"], "speed_ratio"),
        (["export", "--method", "bogus"], "--method"),
        (["export", "--max-steps", "0"], "--max-steps"),
        (["export", "--evader", "teleport"], "evader"),
    ],
)
def test_bad_export_arguments_exit_2(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        cli.main([*args, "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_bad_run_arguments_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", str(tmp_path)])
    assert exc.value.code == 2 and "main.py" in capsys.readouterr().err
    (tmp_path / "main.py").write_text("print('{}')\n")
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", str(tmp_path), "--rps", str(tmp_path)])
    assert exc.value.code == 2 and "--rps" in capsys.readouterr().err


def test_export_refuses_a_folder_with_files(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("mine")
    with pytest.raises(SystemExit) as exc:
        cli.main(["export", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "empty" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_failing_script_is_reported(tmp_path, capsys):
    (tmp_path / "main.py").write_text("raise SystemExit(3)\n")
    from tests._rps import v1_root

    assert cli.main(["run", str(tmp_path), "--rps", str(v1_root())]) == 1
    assert "exit status 3" in capsys.readouterr().err
