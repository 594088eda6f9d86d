"""Test sentences for the visual TTS: English and German, rich in bilabials, rounding and
open vowels, with the voices that speak them."""

ENGLISH = (
    "The quick brown fox jumps over the lazy dog.",
    "Bob and Pam bought a bumper box of maple muffins.",
    "She sells sea shells by the sea shore.",
    "Peter Piper picked a peck of pickled peppers.",
    "My mother made marmalade from bitter plums.",
    "Would you like a cup of warm milk before bed?",
    "Thinking about the weather makes me happy.",
    "Please put the blue book back on the bottom shelf.",
    "A big black bug bit a big black bear.",
    "Good morning, how are you today?",
    "Judge Smith moved the meeting to Monday morning.",
    "We measured the maximum amplitude of each phoneme.",
)
GERMAN = (
    "Guten Morgen, wie geht es Ihnen heute?",
    "Meine Mutter backt mittwochs Pflaumenkuchen.",
    "Zwölf Boxkämpfer jagen Viktor quer über den großen Sylter Deich.",
    "Bitte bringen Sie mir ein Butterbrot mit Marmelade.",
    "Der Ball rollt über die Wiese bis zum Baum.",
    "Im Sommer schwimmen wir gern im blauen Meer.",
    "Papa baut ein Modellboot aus Pappe und Bambus.",
    "Ich möchte zwei Brötchen und eine Tasse Milch.",
    "Die Bahn kommt pünktlich um acht Uhr morgens.",
    "Wir machen eine Pause am Brunnen im Park.",
    "Fünf Freunde fahren mit dem Fahrrad nach München.",
    "Morgen Abend besuchen wir die Oma in Bremen.",
)
CORPUS = tuple(("en", s) for s in ENGLISH) + tuple(("de", s) for s in GERMAN)
