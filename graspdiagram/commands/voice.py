"""`graspdiagram hear FILE` (or `--mic SECONDS`) and `graspdiagram bench voice`.

hear: transcript, intent, object phrase and, against a store, the learned object it means
(Whisper's n-best rescored as commands, graspdiagram.language.rescore; --no-rescore: free text).
bench voice: espeak-ng commands across voices, speeds and noise -> accuracy, refused and
wrong-action rates + latency; `--set dev` is the development set the settings were chosen on.
Heavy imports (faster_whisper, torch) happen inside the functions: `--help` stays fast.
"""

from __future__ import annotations

import argparse
import json
import os
import sys


def register(sub, bench_sub) -> None:
    hear = sub.add_parser("hear", help="recognise a spoken command (file or microphone)",
                          description="Transcribe a spoken command and interpret it: intent "
                                      "(learn | pick | unknown), object phrase, matched object.")
    hear.add_argument("file", nargs="?", help="audio file (WAV, FLAC, OGG ...); leave out with --mic")
    hear.add_argument("--mic", type=float, metavar="SECONDS", help="record this long from the microphone instead")
    hear.add_argument("--json", action="store_true", help="print one JSON object")
    hear.add_argument("--store", help="object store to match against (default: the default store, if it exists)")
    hear.add_argument("--model", metavar="DIR",
                      help="faster-whisper model folder, e.g. Whisper base (default: tiny.en)")
    hear.add_argument("--threshold", type=float, default=0.6, help="cosine similarity to accept a match (0.6)")
    _add_recognizer_options(hear)
    hear.add_argument("--no-rescore", action="store_true",
                      help="take Whisper's free transcript as it is (no rescoring of command candidates)")
    hear.set_defaults(func=run_hear)

    bench = bench_sub.add_parser("voice", help="spoken-command accuracy and latency (espeak-ng speech)")
    bench.add_argument("--json", metavar="PATH", required=True, help="where to write the report")
    bench.add_argument("--set", choices=("bench", "dev"), default="bench",
                       help="command set: 'bench' (reported) or 'dev' (other names, phrasings, voices; "
                            "where the recognizer's settings were chosen)")
    bench.add_argument("--voices", nargs="+", help="espeak-ng voices (default: the set's)")
    bench.add_argument("--speeds", nargs="+", type=int, help="words per minute (default: the set's)")
    bench.add_argument("--snr", nargs="+", default=["clean", "20", "10"],
                       help="noise conditions: 'clean' or an SNR in dB (white noise)")
    bench.add_argument("--per-condition", type=int, help="commands per voice x speed x noise (default: the set's)")
    bench.add_argument("--seed", type=int, help="default: the set's (bench 0, dev 100)")
    bench.add_argument("--model", metavar="DIR", help="faster-whisper model folder (default: tiny.en)")
    bench.add_argument("--threshold", type=float, default=0.6)
    _add_recognizer_options(bench)
    bench.add_argument("--no-rescore", action="store_true", help="the free beam search alone, for comparison")
    bench.set_defaults(func=run_bench_voice)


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


def _store_for(path: str | None):
    """The store to match against: the given one, else the default one if it exists."""
    from graspdiagram import paths
    from graspdiagram.store import ObjectStore

    if path is not None:
        return ObjectStore(path)
    default = paths.default_store_path()
    return ObjectStore(default) if default.is_file() else None


def run_hear(args: argparse.Namespace) -> int:
    from graspdiagram.errors import AudioError
    from graspdiagram.language import audio
    from graspdiagram.language.interpret import interpret_transcript
    from graspdiagram.language.rescore import make_recognizer
    from graspdiagram.language.semantic import default_encoder

    if (args.file is None) == (args.mic is None):
        raise AudioError("give either an audio FILE or --mic SECONDS", "e.g. graspdiagram hear command.wav")
    clip = audio.load_audio(args.file) if args.file else audio.record_microphone(args.mic)
    recognizer = make_recognizer(args.model, args.window, args.first_window or None, args.encoder,
                                 not args.no_denoise, not args.no_rescore)
    store = _store_for(args.store)
    names, embeddings, encoder = [], None, None
    if store is not None:
        with store:
            encoder = default_encoder()
            names, embeddings = store.name_embeddings()
    transcript = recognizer.transcribe(clip, hotwords=names)
    import numpy as np

    result = interpret_transcript(transcript, names,
                                  embeddings if embeddings is not None else np.zeros((0, 0), np.float32),
                                  threshold=args.threshold, encoder=encoder)
    heard = transcript.heard or transcript.text
    report = {
        **result.as_dict(), "heard": heard, "alternatives": list(transcript.alternatives),
        "rescored": transcript.rescored, "ambiguous": list(transcript.ambiguous),
        "recognizer": recognizer.name, "recognition_s": round(transcript.seconds, 3),
        "window_s": transcript.window_s,
        "clip_s": round(clip.seconds, 3), "store": None if store is None else str(store.path),
    }
    report.pop("sequence", None)
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"heard:      {heard!r}  ({transcript.seconds:.2f} s for {clip.seconds:.1f} s of audio, "
          f"{transcript.window_s:g} s encoder window)")
    if result.text != heard:
        how = "rescored as a command" if transcript.rescored else "a near-equal hypothesis"
        print(f"understood: {result.text!r}  ({how})")
    print(f"intent:     {result.intent}")
    print(f"object:     {result.object or '-'}")
    if store is None:
        print("match:      - (no store; pass --store PATH)")
    elif result.match:
        print(f"match:      {result.match} (similarity {result.similarity:.2f})")
    else:
        print("match:      -")
    if transcript.ambiguous:
        print(f"unsure:     {' or '.join(transcript.ambiguous)}")
    if result.message:
        print(f"note:       {result.message}")
    return 0


def _snr(value: str) -> float | None:
    return None if value.lower() in ("clean", "none") else float(value)


def run_bench_voice(args: argparse.Namespace) -> int:
    from graspdiagram.bench.voice import VoiceBenchConfig, dev_config, espeak_path, format_table, run_voice_bench
    from graspdiagram.errors import AudioError

    if espeak_path() is None:
        raise AudioError("espeak-ng is not installed; the voice benchmark synthesises its commands with it",
                         "apt-get install espeak-ng (make system-deps)")
    given = dict(voices=tuple(args.voices) if args.voices else None,
                 speeds_wpm=tuple(args.speeds) if args.speeds else None,
                 commands_per_condition=args.per_condition, seed=args.seed)
    overrides = dict({k: v for k, v in given.items() if v is not None},
                     snr_db=tuple(_snr(s) for s in args.snr), model_dir=args.model, window_s=args.window,
                     first_window_s=args.first_window or None,
                     encoder=args.encoder, denoise=not args.no_denoise, threshold=args.threshold,
                     rescore=not args.no_rescore)
    config = dev_config(**overrides) if args.set == "dev" else VoiceBenchConfig(**overrides)
    report = run_voice_bench(config, progress=sys.stderr.isatty())
    report["load_average"] = os.getloadavg()
    report["cpu_count"] = os.cpu_count()
    print(format_table(report))
    from graspdiagram.atomic import write_json

    out = write_json(args.json, report, indent=1)
    print(f"report written to {out}")
    return 0
