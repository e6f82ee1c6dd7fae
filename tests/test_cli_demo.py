"""The demo's argument errors are clear, and nothing runs before they are found."""

from graspdiagram.cli import main


def test_a_missing_recording_is_named_before_anything_loads(tmp_path, capsys):
    assert main(["demo", "--headless", "--say", str(tmp_path / "nope.wav")]) == 2
    err = capsys.readouterr().err
    assert "nope.wav does not exist" in err and "fix:" in err


def test_an_unreadable_recording_is_refused(tmp_path, capsys):
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"not audio at all")
    assert main(["demo", "--headless", "--say", str(bad)]) == 2
    assert "bad.wav" in capsys.readouterr().err


def test_the_default_method_is_imitation(capsys):
    from graspdiagram.cli import build_parser

    args = build_parser().parse_args(["demo"])
    assert args.method == "imitation" and args.arm is None and args.voice is None  # clips; text on hardware


def test_bench_imitation_refuses_bad_counts(capsys, tmp_path):
    assert main(["bench", "imitation", "--arm", "gen3", "--trials", "0", "--json", str(tmp_path / "x.json")]) == 2
    assert "trials" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_the_voices_that_do_not_fit_the_station_are_refused_with_what_works(capsys):
    assert main(["demo", "--headless", "--hardware", "--voice", "clips"]) == 2
    err = capsys.readouterr().err
    assert "the requests are yours" in err and "--voice text" in err and "--voice mic" in err
    assert main(["demo", "--headless", "--voice", "mic"]) == 2
    err = capsys.readouterr().err
    assert "in simulation the simulated person speaks" in err and "--hardware" in err
