"""Hand-written paraphrases of the Table V instructions and what they must parse to, in two sets.

Word order, politeness, synonyms, articles, capitalisation and punctuation vary; the expected
workspaces are the canonical names and the manipulation is the instruction without its
workspace phrases and politeness.

- :data:`DEV_PARAPHRASES`: the cases the rules grammar was written and debugged against
  (its pass rate says little about new text).
- :data:`HELD_OUT_PARAPHRASES`: written after the grammar, with sentence shapes, synonyms and word
  orders the dev set does not use, and never used to change the grammar. Its pass rate is
  measured (``benchmarks/parser_paraphrases.py``), not tuned.
"""

from __future__ import annotations

SOFA, CHAIR = "bedroom sofa", "bedroom chair"
CARPET, BALCONY = "living room carpet", "balcony bed"
GBED, GTABLE = "guest room bed", "guest room table"
LAUNDRY, SINK = "laundry room floor", "bathroom sink"
DESK, OCORNER = "office room desk", "office room corner"
LCORNER = "living room corner"
BFLOOR, DRESSER = "bedroom floor", "drawer dresser"
PANTRY, LTABLE = "kitchen pantry basket", "living room table"


def _two(a: str, b: str, manipulation: str) -> list[tuple[str, str]]:
    return [(a, manipulation), (b, manipulation)]


DEV_PARAPHRASES: list[tuple[str, list[tuple[str, str]]]] = [
    # Task A / B: one workspace
    (
        "Please pack all the red blocks on the bedroom sofa into the brown box.",
        [(SOFA, "pack all the red blocks into the brown box")],
    ),
    (
        "Could you pack all the red blocks on the bedroom sofa to the brown box?",
        [(SOFA, "pack all the red blocks to the brown box")],
    ),
    (
        "On the bedroom sofa, pack all the blue blocks into the brown box",
        [(SOFA, "pack all the blue blocks into the brown box")],
    ),
    (
        "PACK ALL THE RED BLOCKS ON THE BEDROOM SOFA TO THE BROWN BOX",
        [(SOFA, "pack all the red blocks to the brown box")],
    ),
    (
        "pack every green block on the bedroom couch into the brown box",
        [(SOFA, "pack every green block into the brown box")],
    ),
    (
        "go to the bedroom sofa and pack all the yellow blocks into the brown box",
        [(SOFA, "pack all the yellow blocks into the brown box")],
    ),
    (
        "put all the red blocks from the sofa in the bedroom into the brown box, please",
        [(SOFA, "put all the red blocks into the brown box")],
    ),
    (
        "pack all the rubber duck objects on the bedroom sofa into the brown box that is also on the bedroom sofa",
        [(SOFA, "pack all the rubber duck objects into the brown box")],
    ),
    (
        "Kindly pack all the hammer objects from the sofa in the bedroom to the brown box",
        [(SOFA, "pack all the hammer objects to the brown box")],
    ),
    (
        "pack all the red blocks on the bedroom's sofa to the brown box!",
        [(SOFA, "pack all the red blocks to the brown box")],
    ),
    # Task C / D: sofa -> chair
    (
        "pack the mug on the bedroom sofa into the brown box on the bedroom chair",
        _two(SOFA, CHAIR, "pack the mug into the brown box"),
    ),
    (
        "Could you please move the rubber duck from the bedroom sofa into the brown box on the bedroom chair?",
        _two(SOFA, CHAIR, "move the rubber duck into the brown box"),
    ),
    (
        "take the teddy bear off the bedroom sofa and put it in the brown box on the bedroom chair",
        _two(SOFA, CHAIR, "take the teddy bear and put it in the brown box"),
    ),
    (
        "From the bedroom sofa, pack the rubber duck into the brown box on the bedroom chair.",
        _two(SOFA, CHAIR, "pack the rubber duck into the brown box"),
    ),
    (
        "place the red star from the sofa in the bedroom into the star hole on the chair in the bedroom",
        _two(SOFA, CHAIR, "place the red star into the star hole"),
    ),
    (
        "put the green letter r shape on the bedroom couch in the letter r shape hole on the bedroom armchair",
        _two(SOFA, CHAIR, "put the green letter r shape in the letter r shape hole"),
    ),
    (
        "Pick up the mug on the bedroom sofa and drop it into the brown box on the bedroom chair",
        _two(SOFA, CHAIR, "pick up the mug and drop it into the brown box"),
    ),
    (
        "please bring the rubber duck from the bedroom sofa to the brown box on the bedroom chair, thanks",
        _two(SOFA, CHAIR, "bring the rubber duck to the brown box"),
    ),
    (
        "In the bedroom, pack the mug from the sofa into the brown box on the chair",
        _two(SOFA, CHAIR, "pack the mug into the brown box"),
    ),
    (
        "pack the mug that is on the bedroom sofa into the brown box on the bedroom chair",
        _two(SOFA, CHAIR, "pack the mug into the brown box"),
    ),
    # Task E-H: carpet -> balcony bed
    (
        "put the pentagon on the living room carpet into the brown box on the balcony bed",
        _two(CARPET, BALCONY, "put the pentagon into the brown box"),
    ),
    (
        "put the red blocks on the livingroom carpet in the blue bowl on the balcony bed",
        _two(CARPET, BALCONY, "put the red blocks in the blue bowl"),
    ),
    (
        "Move the green blocks from the living-room rug to the yellow bowl on the bed on the balcony.",
        _two(CARPET, BALCONY, "move the green blocks to the yellow bowl"),
    ),
    (
        "carry the heart from the carpet in the living room to the brown box on the balcony bed",
        _two(CARPET, BALCONY, "carry the heart to the brown box"),
    ),
    (
        "could you put the red blocks on the living room carpet onto the blue bowl on the balcony bed",
        _two(CARPET, BALCONY, "put the red blocks onto the blue bowl"),
    ),
    (
        "Put the star on the living room carpet into the brown box on the balcony bed, please.",
        _two(CARPET, BALCONY, "put the star into the brown box"),
    ),
    (
        "grab the blue blocks off the living room carpet and place them in the red bowl on the balcony bed",
        _two(CARPET, BALCONY, "grab the blue blocks and place them in the red bowl"),
    ),
    # Task I: guest room
    (
        "pack all the supplement bottles from the bed into the brown wood box on the table in the guestroom",
        _two(GBED, GTABLE, "pack all the supplement bottles into the brown wood box"),
    ),
    (
        "In the guest room, pack all the supplement bottles from the bed into the brown wood box on the table",
        _two(GBED, GTABLE, "pack all the supplement bottles into the brown wood box"),
    ),
    (
        "Please put all the supplement bottles from the guest room bed into the brown wood box on the guest room table.",
        _two(GBED, GTABLE, "put all the supplement bottles into the brown wood box"),
    ),
    (
        "pick all the supplement bottles off the bed in the guest room and put them in the brown wood box on the table",
        _two(GBED, GTABLE, "pick all the supplement bottles and put them in the brown wood box"),
    ),
    # the abstract's example (issue 11): the box is only said to be in the guest room, so its
    # workspace is a phrase for the map to find, not the bed
    ("pack the bottles from the bed to the box in the guestroom",
     _two(GBED, "the box in the guest room", "pack the bottles to the box")),
    (
        "move every supplement bottle from the bed in the guest bedroom to the brown wood box on the table",
        _two(GBED, GTABLE, "move every supplement bottle to the brown wood box"),
    ),
    # Task J: laundry -> bathroom
    (
        "pack the boots in the laundry room into the black basket in front of the bathroom sink",
        _two(LAUNDRY, SINK, "pack the boots into the black basket"),
    ),
    (
        "Put the sneakers from the laundry room floor into the black basket in front of the sink in the bathroom.",
        _two(LAUNDRY, SINK, "put the sneakers into the black basket"),
    ),
    (
        "could you pick the sandals on the floor of the laundry room and put them in the black basket in front of the bathroom sink",
        _two(LAUNDRY, SINK, "pick the sandals and put them in the black basket"),
    ),
    (
        "In the laundry room, pack the boots into the black basket in front of the sink",
        _two(LAUNDRY, SINK, "pack the boots into the black basket"),
    ),
    (
        "take the boots from the laundry room to the black basket in front of the bathroom sink",
        _two(LAUNDRY, SINK, "take the boots to the black basket"),
    ),
    (
        "pack the high heels on the laundry room ground into the black basket next to the bathroom sink",
        _two(LAUNDRY, SINK, "pack the high heels into the black basket"),
    ),
    # Task K: office desk -> corner
    (
        "toss the food boxes on the office desk into the grey trash bin in the corner",
        _two(DESK, OCORNER, "toss the food boxes into the grey trash bin"),
    ),
    (
        "Throw the food boxes from the officeroom desk in the grey trash bin in the corner.",
        _two(DESK, OCORNER, "throw the food boxes in the grey trash bin"),
    ),
    (
        "please toss all the food boxes on the desk in the office room into the grey trash bin in the corner",
        _two(DESK, OCORNER, "toss all the food boxes into the grey trash bin"),
    ),
    (
        "In the office room, toss the food boxes on the desk into the grey trash bin in the corner",
        _two(DESK, OCORNER, "toss the food boxes into the grey trash bin"),
    ),
    (
        "dump the food boxes from the office room desk into the gray trash bin in the far corner",
        _two(DESK, OCORNER, "dump the food boxes into the gray trash bin"),
    ),
    (
        "toss the food boxes on the office room desk to the grey trash bin in the corner of the office room",
        _two(DESK, OCORNER, "toss the food boxes to the grey trash bin"),
    ),
    # Task L: carpet -> corner (living room B)
    (
        "stack the green cups from the living room carpet in the living room corner",
        _two(CARPET, LCORNER, "stack the green cups"),
    ),
    (
        "Please stack the red cups from the living room rug onto the red cups in the living room corner.",
        _two(CARPET, LCORNER, "stack the red cups onto the red cups"),
    ),
    (
        "move the blue cups from the carpet in the living room to the corner of the living room",
        _two(CARPET, LCORNER, "move the blue cups"),
    ),
    (
        "stack the green cups on the living room carpet on top of the green cups in the living room corner",
        _two(CARPET, LCORNER, "stack the green cups on top of the green cups"),
    ),
    # Task M / O: bedroom floor -> drawer dresser
    (
        "pick the toy car on the bedroom floor into the blue basket beside the drawer dresser",
        _two(BFLOOR, DRESSER, "pick the toy car into the blue basket"),
    ),
    (
        "Take the teddy bear from the bedroom ground and put it in the wooden crate beside the drawer dresser.",
        _two(BFLOOR, DRESSER, "take the teddy bear and put it in the wooden crate"),
    ),
    (
        "pack the toy dinosaur on the floor of the bedroom into the pink bin next to the drawer dresser",
        _two(BFLOOR, DRESSER, "pack the toy dinosaur into the pink bin"),
    ),
    (
        "could you take the plush rabbit on the bedroom floor to the green box by the dresser",
        _two(BFLOOR, DRESSER, "take the plush rabbit to the green box"),
    ),
    (
        "put the rubber ball from the bedroom ground into the blue basket beside the chest of drawers",
        _two(BFLOOR, DRESSER, "put the rubber ball into the blue basket"),
    ),
    (
        "Pick up the toy train on the bedroom ground and place it in the green box beside the drawer dresser please",
        _two(BFLOOR, DRESSER, "pick up the toy train and place it in the green box"),
    ),
    # Task N / P: pantry basket -> living room table
    (
        "take the red towel from the kitchen pantry basket and put it on the blue plate on the living room table",
        _two(PANTRY, LTABLE, "take the red towel and put it on the blue plate"),
    ),
    (
        "Please take the yellow towel out of the kitchen pantry basket and put it onto the green plate on the living room table.",
        _two(PANTRY, LTABLE, "take the yellow towel and put it onto the green plate"),
    ),
    (
        "grab the white towel from the pantry basket in the kitchen and lay it on the black plate on the table in the living room",
        _two(PANTRY, LTABLE, "grab the white towel and lay it on the black plate"),
    ),
    (
        "From the kitchen pantry basket, take the blue towel and put it on the red plate on the living room table",
        _two(PANTRY, LTABLE, "take the blue towel and put it on the red plate"),
    ),
    (
        "move the green towel from the kitchen pantry to the white plate on the living room table",
        _two(PANTRY, LTABLE, "move the green towel to the white plate"),
    ),
    (
        "bring the orange towel in the kitchen pantry basket to the yellow plate on the livingroom table",
        _two(PANTRY, LTABLE, "bring the orange towel to the yellow plate"),
    ),
    (
        "take the red towel from the kitchen pantry basket and then put it on the blue plate on the living room table",
        _two(PANTRY, LTABLE, "take the red towel and then put it on the blue plate"),
    ),
    (
        "put the pink towel from the kitchen pantry basket on the blue plate on the living room table",
        _two(PANTRY, LTABLE, "put the pink towel on the blue plate"),
    ),
    # navigation preambles and sequences
    (
        "Go to the office room desk and toss the food boxes into the grey trash bin in the corner",
        _two(DESK, OCORNER, "toss the food boxes into the grey trash bin"),
    ),
    (
        "head over to the bedroom sofa, then pack all the red blocks into the brown box",
        [(SOFA, "pack all the red blocks into the brown box")],
    ),
    (
        "pack all the red blocks on the bedroom sofa into the brown box, then stack the green cups from the living room carpet to the living room corner",
        [
            (SOFA, "pack all the red blocks into the brown box"),
            (CARPET, "stack the green cups"),
            (LCORNER, "stack the green cups"),
        ],
    ),
    (
        "toss the food boxes on the office room desk into the grey trash bin in the corner; then pack the boots in the laundry room into the black basket in front of the bathroom sink",
        _two(DESK, OCORNER, "toss the food boxes into the grey trash bin")
        + _two(LAUNDRY, SINK, "pack the boots into the black basket"),
    ),
    (
        "I'd like you to put the red blocks on the living room carpet into the blue bowl on the balcony bed",
        _two(CARPET, BALCONY, "put the red blocks into the blue bowl"),
    ),
    (
        "hey robot, pack the mug on the bedroom sofa into the brown box on the bedroom chair for me",
        _two(SOFA, CHAIR, "pack the mug into the brown box"),
    ),
    (
        "   pack  the   mug on the bedroom sofa   into the brown box on the bedroom chair   ",
        _two(SOFA, CHAIR, "pack the mug into the brown box"),
    ),
    (
        "pack the mug on the bedroom sofa into the brown box on the bedroom chair\u2026",
        _two(SOFA, CHAIR, "pack the mug into the brown box"),
    ),
    # a second batch, written before running the parser on it
    (
        "Can you pack all of the red blocks on the bedroom sofa into the brown box?",
        [(SOFA, "pack all of the red blocks into the brown box")],
    ),
    (
        "would you kindly put the red blocks sitting on the bedroom sofa into the brown box",
        [(SOFA, "put the red blocks into the brown box")],
    ),
    (
        "The red blocks on the bedroom sofa: pack them into the brown box",
        [(SOFA, "pack the red blocks into the brown box")],
    ),
    (
        "pack the red blocks on the bedroom sofa in the brown box",
        [(SOFA, "pack the red blocks in the brown box")],
    ),
    (
        "Transfer the mug from the bedroom sofa to the brown box on the bedroom chair.",
        _two(SOFA, CHAIR, "transfer the mug to the brown box"),
    ),
    (
        "pack the mug on the sofa into the brown box on the chair",
        _two(SOFA, CHAIR, "pack the mug into the brown box"),
    ),
    (
        "relocate the rubber duck from the bedroom sofa into the brown box sitting on the bedroom chair",
        _two(SOFA, CHAIR, "relocate the rubber duck into the brown box"),
    ),
    (
        "now put the red blocks on the living room carpet into the blue bowl on the balcony bed",
        _two(CARPET, BALCONY, "put the red blocks into the blue bowl"),
    ),
    (
        "put the red blocks on the living room carpet into the blue bowl that is on the balcony bed",
        _two(CARPET, BALCONY, "put the red blocks into the blue bowl"),
    ),
    (
        "Put the red blocks from the living room carpet into the blue bowl on the balcony's bed",
        _two(CARPET, BALCONY, "put the red blocks into the blue bowl"),
    ),
    (
        "store all the supplement bottles from the guest room bed in the brown wood box on the guest room table",
        _two(GBED, GTABLE, "store all the supplement bottles in the brown wood box"),
    ),
    (
        "put the boots in the laundry room in the black basket in front of the bathroom sink",
        _two(LAUNDRY, SINK, "put the boots in the black basket"),
    ),
    (
        "collect the sneakers from the laundry room floor and drop them into the black basket by the bathroom sink",
        _two(LAUNDRY, SINK, "collect the sneakers and drop them into the black basket"),
    ),
    (
        "chuck the food boxes on the office room desk into the grey trash bin in the corner",
        _two(DESK, OCORNER, "chuck the food boxes into the grey trash bin"),
    ),
    (
        "toss the food boxes on the desk in the office into the grey trash bin in the corner",
        _two(DESK, OCORNER, "toss the food boxes into the grey trash bin"),
    ),
    (
        "throw away the food boxes on the office room desk into the grey trash bin in the corner",
        _two(DESK, OCORNER, "throw away the food boxes into the grey trash bin"),
    ),
    (
        "stack the green cups on the living room carpet onto the green cups in the corner of the living room",
        _two(CARPET, LCORNER, "stack the green cups onto the green cups"),
    ),
    (
        "stack the green cups from the living room carpet to the corner",
        _two(CARPET, LCORNER, "stack the green cups"),
    ),
    (
        "sort the toy car from the bedroom floor into the blue basket beside the drawer dresser",
        _two(BFLOOR, DRESSER, "sort the toy car into the blue basket"),
    ),
    (
        "put the teddy bear lying on the bedroom floor in the wooden crate beside the dresser",
        _two(BFLOOR, DRESSER, "put the teddy bear in the wooden crate"),
    ),
    (
        "take the red towel out of the pantry basket in the kitchen and put it on the blue plate on the living room table",
        _two(PANTRY, LTABLE, "take the red towel and put it on the blue plate"),
    ),
    (
        "fetch the red towel from the kitchen pantry basket, and put it on the blue plate on the living room table",
        _two(PANTRY, LTABLE, "fetch the red towel and put it on the blue plate"),
    ),
    (
        "take the red towel from the kitchen pantry basket and put it on the living room table",
        _two(PANTRY, LTABLE, "take the red towel"),
    ),
    (
        "Pack all the red blocks on the bedroom sofa into the brown box. Then toss the food boxes on the office room desk into the grey trash bin in the corner.",
        [(SOFA, "pack all the red blocks into the brown box")]
        + _two(DESK, OCORNER, "toss the food boxes into the grey trash bin"),
    ),
    (
        "first go to the kitchen pantry basket and take the red towel, then put it on the blue plate on the living room table",
        _two(PANTRY, LTABLE, "take the red towel then put it on the blue plate"),
    ),
    (
        "pack the red blocks on the bedroom sofa into the brown box and toss the food boxes on the office room desk into the grey trash bin in the corner",
        [(SOFA, "pack the red blocks into the brown box")]
        + _two(DESK, OCORNER, "toss the food boxes into the grey trash bin"),
    ),
    (
        "'pack all the red blocks on the bedroom sofa to the brown box'",
        [(SOFA, "pack all the red blocks to the brown box")],
    ),
    (
        "pack all the red blocks on the bedroom sofa to the brown box -- thanks!",
        [(SOFA, "pack all the red blocks to the brown box")],
    ),
    (
        "Please, please pack the red blocks on the bedroom sofa into the brown box",
        [(SOFA, "pack the red blocks into the brown box")],
    ),
]

# Dev paraphrases the rules grammar does not read yet (counted in the rate, expected to fail).
UNSUPPORTED: frozenset[str] = frozenset({"The red blocks on the bedroom sofa: pack them into the brown box"})

# Written after the grammar (issue 11) and not used to change it: new shapes (fronted targets,
# relative clauses, "out on the balcony", "both in the guest room"), synonyms the dev set does not
# use (settee, spare room, utility room, washbasin, washroom, lounge, study), other verbs.
HELD_OUT_PARAPHRASES: list[tuple[str, list[tuple[str, str]]]] = [
    (
        "Put the rubber duck that's on the bedroom couch into the brown box on the bedroom armchair",
        _two(SOFA, CHAIR, "put the rubber duck into the brown box"),
    ),
    (
        "pack the mug sitting on the sofa in the bedroom into the brown box sitting on the chair in the bedroom",
        _two(SOFA, CHAIR, "pack the mug into the brown box"),
    ),
    (
        "Pack all of the yellow blocks from the bedroom settee into the brown box",
        [(SOFA, "pack all of the yellow blocks into the brown box")],
    ),
    (
        "Into the brown box, pack all the red blocks from the bedroom sofa",
        [(SOFA, "pack all the red blocks into the brown box")],
    ),
    (
        "place the red star on the bedroom sofa into the star hole, which is on the bedroom chair",
        _two(SOFA, CHAIR, "place the red star into the star hole"),
    ),
    (
        "From the sofa in the bedroom, move the hammer to the brown box on the chair in the bedroom",
        _two(SOFA, CHAIR, "move the hammer to the brown box"),
    ),
    (
        "Robot, please pack all the blue blocks on the bedroom sofa into the brown box.",
        [(SOFA, "pack all the blue blocks into the brown box")],
    ),
    (
        "Please could you put the blue blocks on the living room carpet into the red bowl on the balcony bed",
        _two(CARPET, BALCONY, "put the blue blocks into the red bowl"),
    ),
    (
        "move the pentagon off the rug in the living room and into the brown box on the balcony's bed",
        _two(CARPET, BALCONY, "move the pentagon into the brown box"),
    ),
    (
        "Drop the heart from the living room carpet into the brown box on the bed out on the balcony",
        _two(CARPET, BALCONY, "drop the heart into the brown box"),
    ),
    (
        "Place the green blocks lying on the living room carpet in the yellow bowl on top of the balcony bed",
        _two(CARPET, BALCONY, "place the green blocks in the yellow bowl"),
    ),
    (
        "Can you put the star from the carpet in the living room into the brown box on the bed on the balcony? Thanks!",
        _two(CARPET, BALCONY, "put the star into the brown box"),
    ),
    (
        "In the spare room, move all the supplement bottles from the bed to the brown wood box on the table",
        _two(GBED, GTABLE, "move all the supplement bottles to the brown wood box"),
    ),
    (
        "pack all the supplement bottles lying on the guestroom bed into the brown wood box sitting on the guestroom table",
        _two(GBED, GTABLE, "pack all the supplement bottles into the brown wood box"),
    ),
    (
        "Gather the supplement bottles from the bed and put them in the brown wood box on the table, both in the guest room",
        _two(GBED, GTABLE, "gather the supplement bottles and put them in the brown wood box"),
    ),
    (
        "put every supplement bottle from the bed in the guest room into the wooden box on the guest room table",
        _two(GBED, GTABLE, "put every supplement bottle into the wooden box"),
    ),
    (
        "Put the slippers from the floor of the utility room into the black basket in front of the washbasin in the bathroom",
        _two(LAUNDRY, SINK, "put the slippers into the black basket"),
    ),
    (
        "grab the sneakers in the laundry room and drop them into the black basket by the sink in the washroom",
        _two(LAUNDRY, SINK, "grab the sneakers and drop them into the black basket"),
    ),
    (
        "Bring the boots from the laundry room over to the black basket in front of the bathroom sink",
        _two(LAUNDRY, SINK, "bring the boots over to the black basket"),
    ),
    (
        "Pack the boots lying around the laundry room into the black basket that sits in front of the bathroom sink",
        _two(LAUNDRY, SINK, "pack the boots into the black basket"),
    ),
    (
        "put away the sneakers from the laundry room floor in the black basket in front of the bathroom sink",
        _two(LAUNDRY, SINK, "put away the sneakers in the black basket"),
    ),
    (
        "throw the food boxes on the desk of the office room into the grey trash bin in the corner",
        _two(DESK, OCORNER, "throw the food boxes into the grey trash bin"),
    ),
    (
        "Toss all of the food boxes from the study desk into the grey trash bin standing in the corner",
        _two(DESK, OCORNER, "toss all of the food boxes into the grey trash bin"),
    ),
    (
        "clear the food boxes off the office room desk into the grey trash bin in the office room corner",
        _two(DESK, OCORNER, "clear the food boxes into the grey trash bin"),
    ),
    (
        "Put the food boxes from the desk in the office into the gray trash bin located in the corner",
        _two(DESK, OCORNER, "put the food boxes into the gray trash bin"),
    ),
    (
        "stack the red plant cups from the rug in the living room in the corner of the living room",
        _two(CARPET, LCORNER, "stack the red plant cups"),
    ),
    (
        "Take the green cups off the living room carpet and stack them on the green cups in the living room corner",
        _two(CARPET, LCORNER, "take the green cups and stack them on the green cups"),
    ),
    (
        "In the living room, stack the blue cups from the carpet onto the blue cups in the corner",
        _two(CARPET, LCORNER, "stack the blue cups onto the blue cups"),
    ),
    (
        "Move the yellow cups from the lounge carpet to the lounge corner",
        _two(CARPET, LCORNER, "move the yellow cups"),
    ),
    (
        "Pick up the toy robot from the bedroom floor and place it in the blue basket next to the dresser",
        _two(BFLOOR, DRESSER, "pick up the toy robot and place it in the blue basket"),
    ),
    (
        "put the toy airplane on the floor in the bedroom into the wooden crate beside the chest of drawers",
        _two(BFLOOR, DRESSER, "put the toy airplane into the wooden crate"),
    ),
    (
        "Tidy the toy car and the toy train from the bedroom ground into the pink bin beside the drawer dresser",
        _two(BFLOOR, DRESSER, "tidy the toy car and the toy train into the pink bin"),
    ),
    (
        "take the teddy bear lying on the bedroom ground and drop it in the green box by the drawer dresser",
        _two(BFLOOR, DRESSER, "take the teddy bear and drop it in the green box"),
    ),
    (
        "Please take the purple towel from the pantry basket in the kitchen and put it on the orange plate on the living room table",
        _two(PANTRY, LTABLE, "take the purple towel and put it on the orange plate"),
    ),
    (
        "Lay the blue towel from the kitchen pantry basket on the red plate on the table in the lounge",
        _two(PANTRY, LTABLE, "lay the blue towel on the red plate"),
    ),
    (
        "get the green towel out of the kitchen's pantry basket and place it onto the yellow plate on the living room's table",
        _two(PANTRY, LTABLE, "get the green towel and place it onto the yellow plate"),
    ),
    (
        "Pick the white towel up from the kitchen pantry basket and put it on the black plate on the living room table",
        _two(PANTRY, LTABLE, "pick the white towel up and put it on the black plate"),
    ),
    (
        "Move the red towel from the pantry to the blue plate on the living room table, thank you",
        _two(PANTRY, LTABLE, "move the red towel to the blue plate"),
    ),
    (
        "First pack the red blocks on the bedroom sofa into the brown box, and after that put the pentagon on the living room carpet into the brown box on the balcony bed",
        [(SOFA, "pack the red blocks into the brown box")]
        + _two(CARPET, BALCONY, "put the pentagon into the brown box"),
    ),
    (
        "stack the green cups from the living room carpet in the living room corner, and then toss the food boxes on the office room desk into the grey trash bin in the corner",
        _two(CARPET, LCORNER, "stack the green cups")
        + _two(DESK, OCORNER, "toss the food boxes into the grey trash bin"),
    ),
]
