"""`graspdiagram hear FILE` (or `--mic SECONDS`) and `graspdiagram bench voice`.

hear: transcript, intent, object phrase and, against a store, the learned object it means
(Whisper's n-best rescored as commands, graspdiagram.language.rescore; --no-rescore: free text).
bench voice: espeak-ng commands across voices, speeds and noise -> accuracy, refused and
wrong-action rates + latency, split by names in and out of the code's lists, on one of the
sets of graspdiagram.bench.voice.SETS (docs/evaluation.md; default dev, where settings are chosen).
voice clips: the simulated person's spoken requests (models/voice), made with espeak-ng
(graspdiagram.language.voice_clips).
Heavy imports (faster_whisper, torch) happen inside the functions: `--help` stays fast.
"""

from __future__ import annotations

import argparse
import sys

from graspdiagram.bench.voice import SETS
from graspdiagram.commands.options import Output, add_json_option, add_set_option, add_store_option, check_range
from graspdiagram.errors import AudioError, GraspDiagramError


def register(sub, bench_sub) -> None:
    hear = sub.add_parser("hear", help="recognise a spoken command (file or microphone)",
                          description="Transcribe a spoken command and interpret it: intent "
                                      "(learn | pick | unknown), object phrase, matched object.")
    hear.add_argument("file", nargs="?", help="audio file (WAV, FLAC, OGG ...); leave out with --mic")
    hear.add_argument("--mic", type=float, metavar="SECONDS", help="record this long from the microphone instead")
    add_json_option(hear, "the transcript, intent, object and match")
    add_store_option(hear, "object store to match against (default: the default store, if it exists)")
    hear.add_argument("--model", metavar="DIR",
                      help="tiny.en (default), base (the Whisper base wheels), or a faster-whisper model folder")
    hear.add_argument("--threshold", type=float, default=0.6, help="cosine similarity to accept a match (0.6)")
    _add_recognizer_options(hear)
    hear.add_argument("--no-rescore", action="store_true",
                      help="take Whisper's free transcript as it is (no rescoring of command candidates)")
    hear.set_defaults(func=run_hear)

    bench = bench_sub.add_parser("voice", help="spoken-command accuracy and latency (espeak-ng speech)")
    add_json_option(bench, "the report", required=True)
    add_set_option(bench, {s.name: s for s in SETS})
    bench.add_argument("--voices", nargs="+", help="espeak-ng voices (default: the set's)")
    bench.add_argument("--speeds", nargs="+", type=int, help="words per minute (default: the set's)")
    bench.add_argument("--snr", nargs="+", default=["clean", "20", "10"],
                       help="noise conditions: 'clean' or an SNR in dB (white noise)")
    bench.add_argument("--per-condition", type=int, help="commands per voice x speed x noise (default: the set's)")
    bench.add_argument("--seed", type=int, help="default: the set's (another seed makes the run external)")
    bench.add_argument("--model", metavar="DIR",
                       help="tiny.en (default), base (the Whisper base wheels), or a faster-whisper model folder")
    bench.add_argument("--threshold", type=float, default=0.6)
    _add_recognizer_options(bench)
    bench.add_argument("--no-rescore", action="store_true", help="the free beam search alone, for comparison")
    bench.add_argument("--no-confirm", action="store_true",
                       help="never ask 'did you say X?' (refuse an ambiguous object, learn an unlisted name as heard)")
    bench.add_argument("--no-round-trip", action="store_true",
                       help="skip requesting each learned object again in another voice and phrasing")
    bench.add_argument("--sample", type=int, metavar="N",
                       help="a seeded sample of N of the set's commands (an A/B on a subset of dev)")
    bench.add_argument("--sample-seed", type=int, default=7, help="seed of --sample (7)")
    bench.add_argument("--listed-similarity", choices=("sound", "spelling"), default="sound",
                       help="how a vocabulary name's prior is weighed against what was heard (sound: phonemes)")
    bench.set_defaults(func=run_bench_voice)

    voice = sub.add_parser("voice", help="the simulated person's spoken requests (WAV clips)")
    voice_sub = voice.add_subparsers(dest="voice_command", required=True, metavar="WHAT")
    clips = voice_sub.add_parser("clips", help="make the learn / pick request clips with espeak-ng",
                                 description="Synthesise 'learn X' and 'pick up X' for every shipped object "
                                             "(or --objects) with espeak-ng into WAVs + manifest.json + README.md.")
    clips.add_argument("--out", required=True, metavar="DIR", help="folder to write, e.g. models/voice")
    clips.add_argument("--seed", type=int, help="seed of the voices and phrasings drawn (default: ClipConfig's, 0)")
    clips.add_argument("--objects", nargs="+", metavar="NAME",
                       help="shipped object names (default all); other objects' clips in DIR are kept")
    clips.set_defaults(func=run_voice_clips)


def _add_recognizer_options(parser: argparse.ArgumentParser) -> None:
    from graspdiagram.language.asr import ENCODERS

    parser.add_argument("--window", type=float, metavar="SECONDS", default=30.0,
                        help="audio window Whisper's encoder sees: 30 (its native one, default) or "
                             "less, e.g. 10: faster, a little less accurate (README: voice results)")
    parser.add_argument("--first-window", type=float, metavar="SECONDS", default=10.0,
                        help="hear first in this shorter window, again in --window only when the first "
                             "pass gives no sure command (default 10; 0: one pass in --window)")
    parser.add_argument("--encoder", choices=ENCODERS, default="auto",
                        help="who runs Whisper's encoder: torch (bfloat16 or float32) or CTranslate2 int8; "
                             "auto picks by the CPU's instructions (WhisperConfig.encoder)")
    parser.add_argument("--no-denoise", action="store_true",
                        help="recognise the audio as it is (no subtraction of steady background noise)")
    parser.add_argument("--names-in-prompt", action="store_true",
                        help="put the store's names after the command prompt in Whisper's context (not as hotwords)")
    parser.add_argument("--vad", action="store_true", help="cut each clip to its speech first (Silero VAD)")
    parser.add_argument("--beam", type=int, default=5, help="Whisper's beam size (5)")


def _store_for(path: str | None):
    """The store to match against: the given one, else the default one if it exists."""
    from graspdiagram import paths
    from graspdiagram.store import ObjectStore

    if path is not None:
        return ObjectStore(path)
    default = paths.default_store_path()
    return ObjectStore(default) if default.is_file() else None


def run_hear(args: argparse.Namespace) -> int:
    from graspdiagram.language import audio
    from graspdiagram.language.interpret import interpret_transcript
    from graspdiagram.language.rescore import make_recognizer
    from graspdiagram.language.semantic import default_encoder

    if (args.file is None) == (args.mic is None):
        raise AudioError("give either an audio FILE or --mic SECONDS", "e.g. graspdiagram hear command.wav")
    check_range("beam", args.beam, 1)
    clip = audio.load_audio(args.file) if args.file else audio.record_microphone(args.mic)
    recognizer = make_recognizer(args.model, args.window, args.first_window or None, args.encoder,
                                 not args.no_denoise, not args.no_rescore, names_in_prompt=args.names_in_prompt,
                                 vad=args.vad, beam_size=args.beam)
    store = _store_for(args.store)
    names, embeddings, encoder, keys = [], None, None, {}
    if store is not None:
        with store:
            encoder = default_encoder()
            names, embeddings = store.name_embeddings()
            keys = store.pronunciations()
    transcript = recognizer.transcribe(clip, hotwords=names)
    import numpy as np

    result = interpret_transcript(transcript, names,
                                  embeddings if embeddings is not None else np.zeros((0, 0), np.float32),
                                  threshold=args.threshold, encoder=encoder, keys=[keys.get(n, "") for n in names])
    heard = transcript.heard or transcript.text
    report = {
        **result.as_dict(), "heard": heard, "alternatives": list(transcript.alternatives),
        "rescored": transcript.rescored, "ambiguous": list(transcript.ambiguous),
        "recognizer": recognizer.name, "recognition_s": round(transcript.seconds, 3),
        "window_s": transcript.window_s,
        "clip_s": round(clip.seconds, 3), "store": None if store is None else str(store.path),
    }
    report.pop("sequence", None)
    out = Output(args.json)
    out.say(f"heard:      {heard!r}  ({transcript.seconds:.2f} s for {clip.seconds:.1f} s of audio, "
            f"{transcript.window_s:g} s encoder window)")
    if result.text != heard:
        how = "rescored as a command" if transcript.rescored else "a near-equal hypothesis"
        out.say(f"understood: {result.text!r}  ({how})")
    out.say(f"intent:     {result.intent}")
    out.say(f"object:     {result.object or '-'}")
    if store is None:
        out.say("match:      - (no store; pass --store PATH)")
    elif result.match:
        out.say(f"match:      {result.match} (similarity {result.similarity:.2f})")
    else:
        out.say("match:      -")
    if transcript.ambiguous:
        out.say(f"unsure:     {' or '.join(transcript.ambiguous)}")
    if result.message:
        out.say(f"note:       {result.message}")
    out.write(report)
    return 0


def _snr(value: str) -> float | None:
    if value.lower() in ("clean", "none"):
        return None
    try:
        return float(value)
    except ValueError:
        raise GraspDiagramError(f"cannot read the noise condition {value!r}",
                                "pass --snr with 'clean' or SNRs in dB, e.g. --snr clean 20 10") from None


def run_bench_voice(args: argparse.Namespace) -> int:
    import subprocess

    from graspdiagram.bench.provenance import RunRecord
    from graspdiagram.bench.voice import bench_set, format_table, make_commands, run_voice_bench, set_config
    from graspdiagram.language.espeak import espeak_path

    record = RunRecord()
    if espeak_path() is None:
        raise AudioError("espeak-ng is not installed; the voice benchmark synthesises its commands with it",
                         "apt-get install espeak-ng (make system-deps)")
    if args.per_condition is not None:
        check_range("per-condition", args.per_condition, 1)
    if args.sample is not None:
        check_range("sample", args.sample, 1)
    check_range("threshold", args.threshold, -1.0, 1.0)
    check_range("beam", args.beam, 1)
    given = dict(voices=tuple(args.voices) if args.voices else None,
                 speeds_wpm=tuple(args.speeds) if args.speeds else None,
                 commands_per_condition=args.per_condition, seed=args.seed)
    overrides = dict({k: v for k, v in given.items() if v is not None},
                     snr_db=tuple(_snr(s) for s in args.snr), model_dir=args.model, window_s=args.window,
                     first_window_s=args.first_window or None,
                     encoder=args.encoder, denoise=not args.no_denoise, threshold=args.threshold,
                     rescore=not args.no_rescore, confirm=not args.no_confirm, names_in_prompt=args.names_in_prompt,
                     vad=args.vad, beam_size=args.beam, round_trip=not args.no_round_trip, sample=args.sample,
                     sample_seed=args.sample_seed, listed_similarity=args.listed_similarity)
    config = set_config(args.set, **overrides)
    make_commands(config)  # a --sample larger than the set is refused here, before any work
    out = Output(args.json)
    out.say(bench_set(config).announce())
    report = run_voice_bench(config, progress=sys.stderr.isatty())
    # the commands' audio is espeak-ng's: another version speaks them otherwise
    espeak = subprocess.run([espeak_path(), "--version"], capture_output=True, text=True).stdout
    report["run"] = record.finish({"bench": config, "espeak_ng": espeak.split("  Data at")[0].strip()})
    out.say(format_table(report))
    out.write(report)
    return 0


def run_voice_clips(args: argparse.Namespace) -> int:
    import subprocess

    from graspdiagram.language.espeak import espeak_path, synthesize
    from graspdiagram.language.voice_clips import ClipConfig, folder_bytes, load_heldout, write_clips
    from graspdiagram.station.objects import object_names

    exe = espeak_path()
    if exe is None:
        raise AudioError("espeak-ng is not installed; `voice clips` synthesises the requests with it",
                         "apt-get install espeak-ng (make system-deps); the shipped clips in models/voice "
                         "need nothing")
    shipped = object_names()
    names = list(dict.fromkeys(args.objects)) if args.objects else shipped
    unknown = [n for n in names if n not in shipped]
    if unknown:
        raise GraspDiagramError(f"unknown object {', '.join(map(repr, unknown))}",
                                f"pass --objects with shipped names: {', '.join(shipped)}")
    version = subprocess.run([exe, "--version"], capture_output=True, text=True).stdout.strip()
    heldout = load_heldout()  # the imitation eval's own names, phrasings and voices (models/voice/heldout.json)
    config = ClipConfig(heldout=heldout) if args.seed is None else ClipConfig(seed=args.seed, heldout=heldout)
    manifest = write_clips(args.out, names, config, synthesize,
                           version.split("  Data at")[0] or "espeak-ng")
    made = [c for c in manifest.all_clips + manifest.answer_clips if c.object in names]
    print(f"wrote {len(made)} clips for {len(names)} objects into {args.out} "
          f"({len(manifest.all_clips) + len(manifest.answer_clips)} clips in all, "
          f"{folder_bytes(manifest) / 1e6:.1f} MB)")
    return 0
