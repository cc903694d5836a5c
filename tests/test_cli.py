"""The command line, run in-process as a user would call it."""

from __future__ import annotations

from PIL import Image

from piprl.cli import main


def test_maps_list(capsys):
    assert main(["maps", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:3] == ["label", "name", "split"]
    assert len(out) == 22
    assert out[1].split()[:4] == ["A", "Bowlus", "train", "108.98"]
    assert out[-1].split()[:3] == ["U", "Hometown", "test"]


def test_maps_show_writes_png(tmp_path, capsys):
    out = tmp_path / "bowlus.png"
    assert main(["maps", "show", "Bowlus", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.size[0] > 400 and im.size[1] > 400


def test_unknown_map_is_one_clear_line(capsys):
    assert main(["maps", "show", "Bowlas"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("piprl: error: no bundled map 'Bowlas'; did you mean 'Bowlus'?")
