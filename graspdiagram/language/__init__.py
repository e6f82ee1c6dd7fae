"""The voice front end (seed 000, III-A/III-B): audio -> transcript -> command -> known object.

- audio.py: files, arrays, microphone -> 16 kHz mono AudioClip; bad-audio errors.
- asr.py: Recognizer protocol; WhisperRecognizer (faster-whisper, tiny.en by default; "base" is
  joined from its two wheels into a cache folder).
- denoise.py: steady background noise subtracted from a clip before recognition.
- whisper_decoder.py: Whisper's text decoder in torch, to score given sentences on a clip.
- whisper_encoder.py: Whisper's audio encoder in torch (bfloat16 where the CPU has bf16 units).
- rescore.py: CommandRecognizer: the n-best rescored as commands (store names, vocabulary),
  heard in a short encoder window first and in the full one when unsure.
- object_vocabulary.py: a prior list of everyday object names, for learn commands.
- intent.py: transcript -> Command(intent learn|pick|unknown, object phrase).
- semantic.py: sentence encoder (all-MiniLM-L6-v2) and the cosine >= 0.6 object match.
- pronounce.py: pronunciation keys (eSpeak NG phonemes) and how alike two names sound.
- interpret.py: the one path from text to an actionable Interpretation (picks by meaning and by
  sound; the robot's questions and the answers to them).
- speech_system.py: the Drake systems SpeechRecognizer and CommandInterpreter.
Nothing heavy is imported here: import the module you need.
"""

import os

# Recognition runs CTranslate2 (Intel OpenMP) and then torch (GNU OpenMP) back to back on the
# same 2 cores; by default each runtime's idle threads spin for a while after every parallel
# region and starve the other (measured: rescoring 4x slower right after a beam search).
# Passive waiting costs nothing measurable here. It only takes effect if set before the
# runtimes start, so it is set when this package is first imported; a user's value wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
