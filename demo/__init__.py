"""`make demo`: the whole loop, as far as it is built, on an embedded default scene."""
