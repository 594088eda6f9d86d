"""IPA phonemes -> MPEG-4 visemes (the 14 of FAP 1), one table for every language.

espeak-ng reports phonemes as IPA (:mod:`pipeline.speech.espeak`), so one table serves
English, German and the other voices.  The classes follow MPEG-4's viseme list
(mpeg4-fba.md 1.4, the same as the Oculus/VRChat set) and extend it by place of
articulation and lip rounding for the symbols it does not name::

    viseme  IPA symbols                                   why
    sil     '' (pause)                                    neutral
    PP      p b m  pf ɸ β                                 bilabial closure (pf starts closed)
    FF      f v  ʋ ɱ                                      lower lip to upper teeth
    TH      θ ð                                           tongue between the teeth
    DD      t d  ʈ ɖ                                      alveolar stop
    kk      k g ɡ ŋ x ç ɣ χ h ɦ ʔ  q ɢ                    velar/uvular/glottal: jaw follows the vowel
    CH      tʃ dʒ ʃ ʒ  tɕ dʑ ɕ ʑ ʂ ʐ                     postalveolar, lips pushed out
    SS      s z  ts dz                                    alveolar fricative, teeth close
    nn      n l ɫ ɲ ʎ  (syllabic əl)                       alveolar nasal / lateral
    RR      r ɹ ɾ ʁ ʀ ɻ                                   rhotic (espeak writes German r as ɾ)
    aa      a ɑ ɐ ʌ æ  aɪ aʊ (first element)             open vowels
    E       e ɛ ə ɜ ɘ  eɪ eə                              mid front / central vowels
    ih      i ɪ j ɨ                                       close front vowels, palatal glide
    oh      o ɔ ɒ ø œ ɞ  ɔɪ oʊ                           mid rounded vowels (incl. front rounded)
    ou      u ʊ w y ʏ ɯ ʉ ɥ                               close rounded vowels, labial glide

A symbol is matched by its longest known prefix after dropping stress, length and
diacritic marks (``ˈ ˌ ː ˑ`` and combining characters left over after NFC composition), so ``aɪə`` and ``iː`` find ``a`` and
``i``; a diphthong takes the viseme of its first element.  Unknown symbols fall back to
``E`` (a neutral mid vowel) and are reported by :func:`unknown_symbols`.
"""

from __future__ import annotations

import unicodedata

from headmodel.faps import VISEMES

__all__ = ["IPA_VISEMES", "phoneme_viseme", "phoneme_visemes", "unknown_symbols",
           "CLOSURE_VISEMES"]

_TABLE = {
    "PP": "p b m pf ɸ β",
    "FF": "f v ʋ ɱ",
    "TH": "θ ð",
    "DD": "t d ʈ ɖ",
    "kk": "k g ɡ ŋ x ç ɣ χ h ɦ ʔ q ɢ",
    "CH": "tʃ dʒ ʃ ʒ tɕ dʑ ɕ ʑ ʂ ʐ",
    "SS": "s z ts dz",
    "nn": "n l ɫ ɲ ʎ əl",
    "RR": "r ɹ ɾ ʁ ʀ ɻ",
    "aa": "a ɑ ɐ ʌ æ",
    "E": "e ɛ ə ɜ ɘ",
    "ih": "i ɪ j ɨ",
    "oh": "o ɔ ɒ ø œ ɞ",
    "ou": "u ʊ w y ʏ ɯ ʉ ɥ",
}
# symbol -> viseme id (0..14)
IPA_VISEMES: dict[str, int] = {s: VISEMES.index(v) for v, syms in _TABLE.items() for s in syms.split()}
_LONGEST = max(len(s) for s in IPA_VISEMES)
_FALLBACK = VISEMES.index("E")
# the visemes whose lips must meet (the mouth-closure rule)
CLOSURE_VISEMES = ("PP",)
_DROP = set("ˈˌːˑ'-_.")


def _base(symbol: str) -> str:
    # NFC keeps ç and other precomposed letters whole; ties and syllabic marks stay separate
    s = unicodedata.normalize("NFC", symbol)
    return "".join(c for c in s if c not in _DROP and not unicodedata.combining(c))


def _lookup(symbol: str) -> int | None:
    if symbol.strip() == "":
        return 0
    s = _base(symbol)
    for n in range(min(_LONGEST, len(s)), 0, -1):
        v = IPA_VISEMES.get(s[:n])
        if v is not None:
            return v
    return None


def phoneme_viseme(symbol: str) -> int:
    """Viseme id 0..14 of one IPA phoneme ('' or blanks = pause -> 0, sil)."""
    v = _lookup(symbol)
    return _FALLBACK if v is None else v


def phoneme_visemes(symbols) -> list[int]:
    """Viseme ids of a sequence of IPA phonemes."""
    return [phoneme_viseme(s) for s in symbols]


def unknown_symbols(symbols) -> list[str]:
    """The symbols the table does not know (mapped to the fallback E), in order, once each."""
    return list(dict.fromkeys(s for s in symbols if _lookup(s) is None))
