"""Every command checks where it will write before it starts: a folder given where a file goes,
or a file where a folder goes, is one line on stderr and exit 2, before any work is done."""

import pytest


@pytest.mark.parametrize("args, needle", [
    (["evaluate", "--data", "{d}", "--json", "{d}"], "--json {d} is a folder"),
    (["evaluate", "--data", "{d}", "--gallery", "{d}/worst.png"],
     "--gallery {d}/worst.png is a folder"),
    (["detect", "x.png", "--json", "{f}/out.json"], "{f} is a file, not a folder"),
    (["train", "--data", "{d}", "--out", "{d}"], "--out {d} is a folder"),
    (["self-mask", "--out", "{d}"], "--out {d} is a folder"),
    (["generate", "--set", "A", "--count", "1", "--seed", "1", "--out", "{f}"],
     "--out {f} is a file"),
    (["grasp", "--out", "{f}"], "--out {f} is a file"),
    (["grasp", "--out", "{d}/g", "--video", "{f}/ep.mp4"], "{f} is a file, not a folder"),
    (["campaign", "--out", "{f}"], "--out {f} is a file"),
    (["reproduce", "--out", "{f}/r"], "{f} is a file, not a folder"),
    (["demo", "--out", "{f}"], "--out {f} is a file"),
    (["train", "--data", "{d}", "--out", "{d}/model.txt"], "give a path ending in .npz"),
    (["self-mask", "--out", "{d}/mask.jpg"], "give a path ending in .png"),
])  # fmt: skip
def test_a_wrong_kind_of_output_path_is_refused_before_any_work(refusal, tmp_path, args,
                                                                  needle):
    d, f = tmp_path / "folder", tmp_path / "file"
    d.mkdir()
    (d / "worst.png").mkdir()
    f.write_text("keep me")
    p = refusal(*(a.format(d=d, f=f) for a in args))
    assert p.returncode == 2 and p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle.format(d=d, f=f) in lines[0], p.stderr
    assert f.read_text() == "keep me"
    assert sorted(x.name for x in d.iterdir()) == ["worst.png"]
