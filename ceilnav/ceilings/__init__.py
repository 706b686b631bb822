"""Ceilings people have, cards placed on them, and how often the cards are read.

:mod:`.textures` draws the ceilings as seeded, repeating textures at the
camera's scale (:data:`GENERATORS`); :mod:`.survey` places cards on them at
random poses and scores a recogniser (:func:`survey`, :func:`views`,
:func:`score`); :mod:`.clutter` draws ceilings with coloured clutter
(:data:`CLUTTER_GENERATORS`) and places cards that it touches
(:func:`touching_views`); :mod:`.diagnosis` says why a ceiling defeats
the vision (:func:`diagnose`). Every public name is importable from ``ceilnav.ceilings``.
"""

from .clutter import CLUTTER_GENERATORS, ducts, posters, touching_views, warm_lights, warm_wood
from .diagnosis import Diagnosis, LostCard, diagnose, recognition_margin_m
from .survey import Survey, View, recogniser, score, survey, views
from .textures import (
    GENERATORS,
    METRES_PER_PIXEL,
    TILE_M,
    Ceiling,
    acoustic_tiles,
    cable_trays,
    card_clear_of_colour,
    light_panels,
    panels,
    plaster,
    signs,
    tile_grid,
    vents_and_sprinklers,
)

__all__ = [
    "Ceiling",
    "METRES_PER_PIXEL",
    "TILE_M",
    "tile_grid",
    "acoustic_tiles",
    "plaster",
    "panels",
    "light_panels",
    "vents_and_sprinklers",
    "cable_trays",
    "signs",
    "GENERATORS",
    "card_clear_of_colour",
    "Survey",
    "View",
    "views",
    "score",
    "recogniser",
    "survey",
    "warm_wood",
    "posters",
    "warm_lights",
    "ducts",
    "CLUTTER_GENERATORS",
    "touching_views",
    "Diagnosis",
    "LostCard",
    "diagnose",
    "recognition_margin_m",
]
