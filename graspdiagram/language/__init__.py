"""The voice front end (seed 000, III-A/III-B): audio -> transcript -> command -> known object.

- audio.py: files, arrays, microphone -> 16 kHz mono AudioClip; bad-audio errors.
- asr.py: Recognizer protocol; WhisperRecognizer (faster-whisper, tiny.en by default).
- intent.py: transcript -> Command(intent learn|pick|unknown, object phrase).
- semantic.py: sentence encoder (all-MiniLM-L6-v2) and the cosine >= 0.6 object match.
- interpret.py: the one path from text to an actionable Interpretation.
- speech_system.py: the Drake systems SpeechRecognizer and CommandInterpreter.
Nothing heavy is imported here: import the module you need.
"""
