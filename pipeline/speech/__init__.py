"""Visual text-to-speech: text with bookmarks -> espeak-ng speech with phoneme timing ->
coarticulated visemes, the model's expressions and own behaviour -> a FAP stream, a wav,
an mp4 with the audio muxed and a timeline picture (docs/speech.md)."""

from pipeline.speech.bookmarks import Bookmark, bookmark_script, parse_bookmarks, plain_text, ssml_text
from pipeline.speech.espeak import (RATE_RANGE_WPM, Phoneme, Speech, VoiceOptions, espeak_available,
                                    read_wav, synthesize, write_wav)

__all__ = ["Bookmark", "bookmark_script", "parse_bookmarks", "plain_text", "ssml_text",
           "RATE_RANGE_WPM", "Phoneme", "Speech", "VoiceOptions", "espeak_available", "read_wav",
           "synthesize", "write_wav"]
