"""Hand-written paraphrases of the Table V instructions and what they must parse to, in two sets.

Word order, politeness, synonyms, articles, capitalisation and punctuation vary. The expected
workspace is each place phrase as the instruction says it (issue 22: the parser knows no
benchmark): its article, modifiers, room and relation ("the sofa in the bedroom", "the bed out on
the balcony", "in front of the bathroom sink"), without a plain preposition ("on", "from"), with
rooms spelled canonically ("the lounge carpet" -> "the living room carpet") and with a room said
for the whole sentence ("In the guest room, ...") added to every place that names none; never a
room borrowed from another place. The manipulation is the instruction without its workspace
phrases and politeness (unchanged by issue 22: the tabletop model's language goal).

- :data:`DEV_PARAPHRASES`: the cases the rules grammar was written and debugged against
  (its pass rate says little about new text).
- :data:`HELD_OUT_PARAPHRASES`: written after the grammar, with sentence shapes, synonyms and word
  orders the dev set does not use, and never used to change the grammar. Its pass rate is
  measured (``benchmarks/parser_paraphrases.py``), not tuned. (Issue 22 rewrote the place
  grammar with this set's earlier misses known; see the benchmark's note.)
"""

from __future__ import annotations


def _two(a: str, b: str, manipulation: str) -> list[tuple[str, str]]:
    return [(a, manipulation), (b, manipulation)]


DEV_PARAPHRASES: list[tuple[str, list[tuple[str, str]]]] = [
    # Task A / B: one workspace
    (
        "Please pack all the red blocks on the bedroom sofa into the brown box.",
        [("the bedroom sofa", "pack all the red blocks into the brown box")],
    ),
    (
        "Could you pack all the red blocks on the bedroom sofa to the brown box?",
        [("the bedroom sofa", "pack all the red blocks to the brown box")],
    ),
    (
        "On the bedroom sofa, pack all the blue blocks into the brown box",
        [("the bedroom sofa", "pack all the blue blocks into the brown box")],
    ),
    (
        "PACK ALL THE RED BLOCKS ON THE BEDROOM SOFA TO THE BROWN BOX",
        [("the bedroom sofa", "pack all the red blocks to the brown box")],
    ),
    (
        "pack every green block on the bedroom couch into the brown box",
        [("the bedroom couch", "pack every green block into the brown box")],
    ),
    (
        "go to the bedroom sofa and pack all the yellow blocks into the brown box",
        [("the bedroom sofa", "pack all the yellow blocks into the brown box")],
    ),
    (
        "put all the red blocks from the sofa in the bedroom into the brown box, please",
        [("the sofa in the bedroom", "put all the red blocks into the brown box")],
    ),
    (
        "pack all the rubber duck objects on the bedroom sofa into the brown box that is also on the bedroom sofa",
        [("the bedroom sofa", "pack all the rubber duck objects into the brown box")],
    ),
    (
        "Kindly pack all the hammer objects from the sofa in the bedroom to the brown box",
        [("the sofa in the bedroom", "pack all the hammer objects to the brown box")],
    ),
    (
        "pack all the red blocks on the bedroom's sofa to the brown box!",
        [("the bedroom sofa", "pack all the red blocks to the brown box")],
    ),
    # Task C / D: sofa -> chair
    (
        "pack the mug on the bedroom sofa into the brown box on the bedroom chair",
        _two("the bedroom sofa", "the bedroom chair", "pack the mug into the brown box"),
    ),
    (
        "Could you please move the rubber duck from the bedroom sofa into the brown box on the bedroom chair?",
        _two("the bedroom sofa", "the bedroom chair", "move the rubber duck into the brown box"),
    ),
    (
        "take the teddy bear off the bedroom sofa and put it in the brown box on the bedroom chair",
        _two("the bedroom sofa", "the bedroom chair", "take the teddy bear and put it in the brown box"),
    ),
    (
        "From the bedroom sofa, pack the rubber duck into the brown box on the bedroom chair.",
        _two("the bedroom sofa", "the bedroom chair", "pack the rubber duck into the brown box"),
    ),
    (
        "place the red star from the sofa in the bedroom into the star hole on the chair in the bedroom",
        _two("the sofa in the bedroom", "the chair in the bedroom", "place the red star into the star hole"),
    ),
    (
        "put the green letter r shape on the bedroom couch in the letter r shape hole on the bedroom armchair",
        _two("the bedroom couch", "the bedroom armchair", "put the green letter r shape in the letter r shape hole"),
    ),
    (
        "Pick up the mug on the bedroom sofa and drop it into the brown box on the bedroom chair",
        _two("the bedroom sofa", "the bedroom chair", "pick up the mug and drop it into the brown box"),
    ),
    (
        "please bring the rubber duck from the bedroom sofa to the brown box on the bedroom chair, thanks",
        _two("the bedroom sofa", "the bedroom chair", "bring the rubber duck to the brown box"),
    ),
    (
        "In the bedroom, pack the mug from the sofa into the brown box on the chair",
        _two("the sofa in the bedroom", "the chair in the bedroom", "pack the mug into the brown box"),
    ),
    (
        "pack the mug that is on the bedroom sofa into the brown box on the bedroom chair",
        _two("the bedroom sofa", "the bedroom chair", "pack the mug into the brown box"),
    ),
    # Task E-H: carpet -> balcony bed
    (
        "put the pentagon on the living room carpet into the brown box on the balcony bed",
        _two("the living room carpet", "the balcony bed", "put the pentagon into the brown box"),
    ),
    (
        "put the red blocks on the livingroom carpet in the blue bowl on the balcony bed",
        _two("the living room carpet", "the balcony bed", "put the red blocks in the blue bowl"),
    ),
    (
        "Move the green blocks from the living-room rug to the yellow bowl on the bed on the balcony.",
        _two("the living room rug", "the bed on the balcony", "move the green blocks to the yellow bowl"),
    ),
    (
        "carry the heart from the carpet in the living room to the brown box on the balcony bed",
        _two("the carpet in the living room", "the balcony bed", "carry the heart to the brown box"),
    ),
    (
        "could you put the red blocks on the living room carpet onto the blue bowl on the balcony bed",
        _two("the living room carpet", "the balcony bed", "put the red blocks onto the blue bowl"),
    ),
    (
        "Put the star on the living room carpet into the brown box on the balcony bed, please.",
        _two("the living room carpet", "the balcony bed", "put the star into the brown box"),
    ),
    (
        "grab the blue blocks off the living room carpet and place them in the red bowl on the balcony bed",
        _two("the living room carpet", "the balcony bed", "grab the blue blocks and place them in the red bowl"),
    ),
    # Task I: guest room
    (
        "pack all the supplement bottles from the bed into the brown wood box on the table in the guestroom",
        _two("the bed", "the table in the guest room", "pack all the supplement bottles into the brown wood box"),
    ),
    (
        "In the guest room, pack all the supplement bottles from the bed into the brown wood box on the table",
        _two("the bed in the guest room", "the table in the guest room", "pack all the supplement bottles into the brown wood box"),
    ),
    (
        "Please put all the supplement bottles from the guest room bed into the brown wood box on the guest room table.",
        _two("the guest room bed", "the guest room table", "put all the supplement bottles into the brown wood box"),
    ),
    (
        "pick all the supplement bottles off the bed in the guest room and put them in the brown wood box on the table",
        _two("the bed in the guest room", "the table", "pick all the supplement bottles and put them in the brown wood box"),
    ),
    # the abstract's example (issue 11): the box is only said to be in the guest room, so its
    # workspace is a phrase for the map to find, not the bed
    (
        "pack the bottles from the bed to the box in the guestroom",
        _two("the bed", "the box in the guest room", "pack the bottles to the box"),
    ),
    (
        "move every supplement bottle from the bed in the guest bedroom to the brown wood box on the table",
        _two("the bed in the guest room", "the table", "move every supplement bottle to the brown wood box"),
    ),
    # Task J: laundry -> bathroom
    (
        "pack the boots in the laundry room into the black basket in front of the bathroom sink",
        _two("the laundry room", "in front of the bathroom sink", "pack the boots into the black basket"),
    ),
    (
        "Put the sneakers from the laundry room floor into the black basket in front of the sink in the bathroom.",
        _two("the laundry room floor", "in front of the sink in the bathroom", "put the sneakers into the black basket"),
    ),
    (
        "could you pick the sandals on the floor of the laundry room and put them in the black basket in front of the bathroom sink",
        _two("the floor of the laundry room", "in front of the bathroom sink", "pick the sandals and put them in the black basket"),
    ),
    (
        "In the laundry room, pack the boots into the black basket in front of the sink",
        _two("the laundry room", "in front of the sink", "pack the boots into the black basket"),
    ),
    (
        "take the boots from the laundry room to the black basket in front of the bathroom sink",
        _two("the laundry room", "in front of the bathroom sink", "take the boots to the black basket"),
    ),
    (
        "pack the high heels on the laundry room ground into the black basket next to the bathroom sink",
        _two("the laundry room ground", "next to the bathroom sink", "pack the high heels into the black basket"),
    ),
    # Task K: office desk -> corner
    (
        "toss the food boxes on the office desk into the grey trash bin in the corner",
        _two("the office room desk", "the corner", "toss the food boxes into the grey trash bin"),
    ),
    (
        "Throw the food boxes from the officeroom desk in the grey trash bin in the corner.",
        _two("the office room desk", "the corner", "throw the food boxes in the grey trash bin"),
    ),
    (
        "please toss all the food boxes on the desk in the office room into the grey trash bin in the corner",
        _two("the desk in the office room", "the corner", "toss all the food boxes into the grey trash bin"),
    ),
    (
        "In the office room, toss the food boxes on the desk into the grey trash bin in the corner",
        _two("the desk in the office room", "the corner in the office room", "toss the food boxes into the grey trash bin"),
    ),
    (
        "dump the food boxes from the office room desk into the gray trash bin in the far corner",
        _two("the office room desk", "the far corner", "dump the food boxes into the gray trash bin"),
    ),
    (
        "toss the food boxes on the office room desk to the grey trash bin in the corner of the office room",
        _two("the office room desk", "the corner of the office room", "toss the food boxes to the grey trash bin"),
    ),
    # Task L: carpet -> corner (living room B)
    (
        "stack the green cups from the living room carpet in the living room corner",
        _two("the living room carpet", "the living room corner", "stack the green cups"),
    ),
    (
        "Please stack the red cups from the living room rug onto the red cups in the living room corner.",
        _two("the living room rug", "the living room corner", "stack the red cups onto the red cups"),
    ),
    (
        "move the blue cups from the carpet in the living room to the corner of the living room",
        _two("the carpet in the living room", "the corner of the living room", "move the blue cups"),
    ),
    (
        "stack the green cups on the living room carpet on top of the green cups in the living room corner",
        _two("the living room carpet", "the living room corner", "stack the green cups on top of the green cups"),
    ),
    # Task M / O: bedroom floor -> drawer dresser
    (
        "pick the toy car on the bedroom floor into the blue basket beside the drawer dresser",
        _two("the bedroom floor", "beside the drawer dresser", "pick the toy car into the blue basket"),
    ),
    (
        "Take the teddy bear from the bedroom ground and put it in the wooden crate beside the drawer dresser.",
        _two("the bedroom ground", "beside the drawer dresser", "take the teddy bear and put it in the wooden crate"),
    ),
    (
        "pack the toy dinosaur on the floor of the bedroom into the pink bin next to the drawer dresser",
        _two("the floor of the bedroom", "next to the drawer dresser", "pack the toy dinosaur into the pink bin"),
    ),
    (
        "could you take the plush rabbit on the bedroom floor to the green box by the dresser",
        _two("the bedroom floor", "by the dresser", "take the plush rabbit to the green box"),
    ),
    (
        "put the rubber ball from the bedroom ground into the blue basket beside the chest of drawers",
        _two("the bedroom ground", "beside the chest of drawers", "put the rubber ball into the blue basket"),
    ),
    (
        "Pick up the toy train on the bedroom ground and place it in the green box beside the drawer dresser please",
        _two("the bedroom ground", "beside the drawer dresser", "pick up the toy train and place it in the green box"),
    ),
    # Task N / P: pantry basket -> living room table
    (
        "take the red towel from the kitchen pantry basket and put it on the blue plate on the living room table",
        _two("the kitchen pantry basket", "the living room table", "take the red towel and put it on the blue plate"),
    ),
    (
        "Please take the yellow towel out of the kitchen pantry basket and put it onto the green plate on the living room table.",
        _two("the kitchen pantry basket", "the living room table", "take the yellow towel and put it onto the green plate"),
    ),
    (
        "grab the white towel from the pantry basket in the kitchen and lay it on the black plate on the table in the living room",
        _two("the pantry basket in the kitchen", "the table in the living room", "grab the white towel and lay it on the black plate"),
    ),
    (
        "From the kitchen pantry basket, take the blue towel and put it on the red plate on the living room table",
        _two("the kitchen pantry basket", "the living room table", "take the blue towel and put it on the red plate"),
    ),
    (
        "move the green towel from the kitchen pantry to the white plate on the living room table",
        _two("the kitchen pantry", "the living room table", "move the green towel to the white plate"),
    ),
    (
        "bring the orange towel in the kitchen pantry basket to the yellow plate on the livingroom table",
        _two("the kitchen pantry basket", "the living room table", "bring the orange towel to the yellow plate"),
    ),
    (
        "take the red towel from the kitchen pantry basket and then put it on the blue plate on the living room table",
        _two("the kitchen pantry basket", "the living room table", "take the red towel and then put it on the blue plate"),
    ),
    (
        "put the pink towel from the kitchen pantry basket on the blue plate on the living room table",
        _two("the kitchen pantry basket", "the living room table", "put the pink towel on the blue plate"),
    ),
    # navigation preambles and sequences
    (
        "Go to the office room desk and toss the food boxes into the grey trash bin in the corner",
        _two("the office room desk", "the corner", "toss the food boxes into the grey trash bin"),
    ),
    (
        "head over to the bedroom sofa, then pack all the red blocks into the brown box",
        [("the bedroom sofa", "pack all the red blocks into the brown box")],
    ),
    (
        "pack all the red blocks on the bedroom sofa into the brown box, then stack the green cups from the living room carpet to the living room corner",
        [("the bedroom sofa", "pack all the red blocks into the brown box"), ("the living room carpet", "stack the green cups"), ("the living room corner", "stack the green cups")],
    ),
    (
        "toss the food boxes on the office room desk into the grey trash bin in the corner; then pack the boots in the laundry room into the black basket in front of the bathroom sink",
        [("the office room desk", "toss the food boxes into the grey trash bin"), ("the corner", "toss the food boxes into the grey trash bin"), ("the laundry room", "pack the boots into the black basket"), ("in front of the bathroom sink", "pack the boots into the black basket")],
    ),
    (
        "I'd like you to put the red blocks on the living room carpet into the blue bowl on the balcony bed",
        _two("the living room carpet", "the balcony bed", "put the red blocks into the blue bowl"),
    ),
    (
        "hey robot, pack the mug on the bedroom sofa into the brown box on the bedroom chair for me",
        _two("the bedroom sofa", "the bedroom chair", "pack the mug into the brown box"),
    ),
    (
        "   pack  the   mug on the bedroom sofa   into the brown box on the bedroom chair   ",
        _two("the bedroom sofa", "the bedroom chair", "pack the mug into the brown box"),
    ),
    (
        "pack the mug on the bedroom sofa into the brown box on the bedroom chair\u2026",
        _two("the bedroom sofa", "the bedroom chair", "pack the mug into the brown box"),
    ),
    # a second batch, written before running the parser on it
    (
        "Can you pack all of the red blocks on the bedroom sofa into the brown box?",
        [("the bedroom sofa", "pack all of the red blocks into the brown box")],
    ),
    (
        "would you kindly put the red blocks sitting on the bedroom sofa into the brown box",
        [("the bedroom sofa", "put the red blocks into the brown box")],
    ),
    (
        "The red blocks on the bedroom sofa: pack them into the brown box",
        [("the bedroom sofa", "pack the red blocks into the brown box")],
    ),
    (
        "pack the red blocks on the bedroom sofa in the brown box",
        [("the bedroom sofa", "pack the red blocks in the brown box")],
    ),
    (
        "Transfer the mug from the bedroom sofa to the brown box on the bedroom chair.",
        _two("the bedroom sofa", "the bedroom chair", "transfer the mug to the brown box"),
    ),
    (
        "pack the mug on the sofa into the brown box on the chair",
        _two("the sofa", "the chair", "pack the mug into the brown box"),
    ),
    (
        "relocate the rubber duck from the bedroom sofa into the brown box sitting on the bedroom chair",
        _two("the bedroom sofa", "the bedroom chair", "relocate the rubber duck into the brown box"),
    ),
    (
        "now put the red blocks on the living room carpet into the blue bowl on the balcony bed",
        _two("the living room carpet", "the balcony bed", "put the red blocks into the blue bowl"),
    ),
    (
        "put the red blocks on the living room carpet into the blue bowl that is on the balcony bed",
        _two("the living room carpet", "the balcony bed", "put the red blocks into the blue bowl"),
    ),
    (
        "Put the red blocks from the living room carpet into the blue bowl on the balcony's bed",
        _two("the living room carpet", "the balcony bed", "put the red blocks into the blue bowl"),
    ),
    (
        "store all the supplement bottles from the guest room bed in the brown wood box on the guest room table",
        _two("the guest room bed", "the guest room table", "store all the supplement bottles in the brown wood box"),
    ),
    (
        "put the boots in the laundry room in the black basket in front of the bathroom sink",
        _two("the laundry room", "in front of the bathroom sink", "put the boots in the black basket"),
    ),
    (
        "collect the sneakers from the laundry room floor and drop them into the black basket by the bathroom sink",
        _two("the laundry room floor", "by the bathroom sink", "collect the sneakers and drop them into the black basket"),
    ),
    (
        "chuck the food boxes on the office room desk into the grey trash bin in the corner",
        _two("the office room desk", "the corner", "chuck the food boxes into the grey trash bin"),
    ),
    (
        "toss the food boxes on the desk in the office into the grey trash bin in the corner",
        _two("the desk in the office room", "the corner", "toss the food boxes into the grey trash bin"),
    ),
    (
        "throw away the food boxes on the office room desk into the grey trash bin in the corner",
        _two("the office room desk", "the corner", "throw away the food boxes into the grey trash bin"),
    ),
    (
        "stack the green cups on the living room carpet onto the green cups in the corner of the living room",
        _two("the living room carpet", "the corner of the living room", "stack the green cups onto the green cups"),
    ),
    (
        "stack the green cups from the living room carpet to the corner",
        _two("the living room carpet", "the corner", "stack the green cups"),
    ),
    (
        "sort the toy car from the bedroom floor into the blue basket beside the drawer dresser",
        _two("the bedroom floor", "beside the drawer dresser", "sort the toy car into the blue basket"),
    ),
    (
        "put the teddy bear lying on the bedroom floor in the wooden crate beside the dresser",
        _two("the bedroom floor", "beside the dresser", "put the teddy bear in the wooden crate"),
    ),
    (
        "take the red towel out of the pantry basket in the kitchen and put it on the blue plate on the living room table",
        _two("the pantry basket in the kitchen", "the living room table", "take the red towel and put it on the blue plate"),
    ),
    (
        "fetch the red towel from the kitchen pantry basket, and put it on the blue plate on the living room table",
        _two("the kitchen pantry basket", "the living room table", "fetch the red towel and put it on the blue plate"),
    ),
    (
        "take the red towel from the kitchen pantry basket and put it on the living room table",
        _two("the kitchen pantry basket", "the living room table", "take the red towel"),
    ),
    (
        "Pack all the red blocks on the bedroom sofa into the brown box. Then toss the food boxes on the office room desk into the grey trash bin in the corner.",
        [("the bedroom sofa", "pack all the red blocks into the brown box"), ("the office room desk", "toss the food boxes into the grey trash bin"), ("the corner", "toss the food boxes into the grey trash bin")],
    ),
    (
        "first go to the kitchen pantry basket and take the red towel, then put it on the blue plate on the living room table",
        _two("the kitchen pantry basket", "the living room table", "take the red towel then put it on the blue plate"),
    ),
    (
        "pack the red blocks on the bedroom sofa into the brown box and toss the food boxes on the office room desk into the grey trash bin in the corner",
        [("the bedroom sofa", "pack the red blocks into the brown box"), ("the office room desk", "toss the food boxes into the grey trash bin"), ("the corner", "toss the food boxes into the grey trash bin")],
    ),
    (
        "'pack all the red blocks on the bedroom sofa to the brown box'",
        [("the bedroom sofa", "pack all the red blocks to the brown box")],
    ),
    (
        "pack all the red blocks on the bedroom sofa to the brown box -- thanks!",
        [("the bedroom sofa", "pack all the red blocks to the brown box")],
    ),
    (
        "Please, please pack the red blocks on the bedroom sofa into the brown box",
        [("the bedroom sofa", "pack the red blocks into the brown box")],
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
        _two("the bedroom couch", "the bedroom armchair", "put the rubber duck into the brown box"),
    ),
    (
        "pack the mug sitting on the sofa in the bedroom into the brown box sitting on the chair in the bedroom",
        _two("the sofa in the bedroom", "the chair in the bedroom", "pack the mug into the brown box"),
    ),
    (
        "Pack all of the yellow blocks from the bedroom settee into the brown box",
        [("the bedroom settee", "pack all of the yellow blocks into the brown box")],
    ),
    (
        "Into the brown box, pack all the red blocks from the bedroom sofa",
        [("the bedroom sofa", "pack all the red blocks into the brown box")],
    ),
    (
        "place the red star on the bedroom sofa into the star hole, which is on the bedroom chair",
        _two("the bedroom sofa", "the bedroom chair", "place the red star into the star hole"),
    ),
    (
        "From the sofa in the bedroom, move the hammer to the brown box on the chair in the bedroom",
        _two("the sofa in the bedroom", "the chair in the bedroom", "move the hammer to the brown box"),
    ),
    (
        "Robot, please pack all the blue blocks on the bedroom sofa into the brown box.",
        [("the bedroom sofa", "pack all the blue blocks into the brown box")],
    ),
    (
        "Please could you put the blue blocks on the living room carpet into the red bowl on the balcony bed",
        _two("the living room carpet", "the balcony bed", "put the blue blocks into the red bowl"),
    ),
    (
        "move the pentagon off the rug in the living room and into the brown box on the balcony's bed",
        _two("the rug in the living room", "the balcony bed", "move the pentagon into the brown box"),
    ),
    (
        "Drop the heart from the living room carpet into the brown box on the bed out on the balcony",
        _two("the living room carpet", "the bed out on the balcony", "drop the heart into the brown box"),
    ),
    (
        "Place the green blocks lying on the living room carpet in the yellow bowl on top of the balcony bed",
        _two("the living room carpet", "the balcony bed", "place the green blocks in the yellow bowl"),
    ),
    (
        "Can you put the star from the carpet in the living room into the brown box on the bed on the balcony? Thanks!",
        _two("the carpet in the living room", "the bed on the balcony", "put the star into the brown box"),
    ),
    (
        "In the spare room, move all the supplement bottles from the bed to the brown wood box on the table",
        _two("the bed in the guest room", "the table in the guest room", "move all the supplement bottles to the brown wood box"),
    ),
    (
        "pack all the supplement bottles lying on the guestroom bed into the brown wood box sitting on the guestroom table",
        _two("the guest room bed", "the guest room table", "pack all the supplement bottles into the brown wood box"),
    ),
    (
        "Gather the supplement bottles from the bed and put them in the brown wood box on the table, both in the guest room",
        _two("the bed in the guest room", "the table in the guest room", "gather the supplement bottles and put them in the brown wood box"),
    ),
    (
        "put every supplement bottle from the bed in the guest room into the wooden box on the guest room table",
        _two("the bed in the guest room", "the guest room table", "put every supplement bottle into the wooden box"),
    ),
    (
        "Put the slippers from the floor of the utility room into the black basket in front of the washbasin in the bathroom",
        _two("the floor of the laundry room", "in front of the washbasin in the bathroom", "put the slippers into the black basket"),
    ),
    (
        "grab the sneakers in the laundry room and drop them into the black basket by the sink in the washroom",
        _two("the laundry room", "by the sink in the bathroom", "grab the sneakers and drop them into the black basket"),
    ),
    (
        "Bring the boots from the laundry room over to the black basket in front of the bathroom sink",
        _two("the laundry room", "in front of the bathroom sink", "bring the boots over to the black basket"),
    ),
    (
        "Pack the boots lying around the laundry room into the black basket that sits in front of the bathroom sink",
        _two("the laundry room", "in front of the bathroom sink", "pack the boots into the black basket"),
    ),
    (
        "put away the sneakers from the laundry room floor in the black basket in front of the bathroom sink",
        _two("the laundry room floor", "in front of the bathroom sink", "put away the sneakers in the black basket"),
    ),
    (
        "throw the food boxes on the desk of the office room into the grey trash bin in the corner",
        _two("the desk of the office room", "the corner", "throw the food boxes into the grey trash bin"),
    ),
    (
        "Toss all of the food boxes from the study desk into the grey trash bin standing in the corner",
        _two("the office room desk", "the corner", "toss all of the food boxes into the grey trash bin"),
    ),
    (
        "clear the food boxes off the office room desk into the grey trash bin in the office room corner",
        _two("the office room desk", "the office room corner", "clear the food boxes into the grey trash bin"),
    ),
    (
        "Put the food boxes from the desk in the office into the gray trash bin located in the corner",
        _two("the desk in the office room", "the corner", "put the food boxes into the gray trash bin"),
    ),
    (
        "stack the red plant cups from the rug in the living room in the corner of the living room",
        _two("the rug in the living room", "the corner of the living room", "stack the red plant cups"),
    ),
    (
        "Take the green cups off the living room carpet and stack them on the green cups in the living room corner",
        _two("the living room carpet", "the living room corner", "take the green cups and stack them on the green cups"),
    ),
    (
        "In the living room, stack the blue cups from the carpet onto the blue cups in the corner",
        _two("the carpet in the living room", "the corner in the living room", "stack the blue cups onto the blue cups"),
    ),
    (
        "Move the yellow cups from the lounge carpet to the lounge corner",
        _two("the living room carpet", "the living room corner", "move the yellow cups"),
    ),
    (
        "Pick up the toy robot from the bedroom floor and place it in the blue basket next to the dresser",
        _two("the bedroom floor", "next to the dresser", "pick up the toy robot and place it in the blue basket"),
    ),
    (
        "put the toy airplane on the floor in the bedroom into the wooden crate beside the chest of drawers",
        _two("the floor in the bedroom", "beside the chest of drawers", "put the toy airplane into the wooden crate"),
    ),
    (
        "Tidy the toy car and the toy train from the bedroom ground into the pink bin beside the drawer dresser",
        _two("the bedroom ground", "beside the drawer dresser", "tidy the toy car and the toy train into the pink bin"),
    ),
    (
        "take the teddy bear lying on the bedroom ground and drop it in the green box by the drawer dresser",
        _two("the bedroom ground", "by the drawer dresser", "take the teddy bear and drop it in the green box"),
    ),
    (
        "Please take the purple towel from the pantry basket in the kitchen and put it on the orange plate on the living room table",
        _two("the pantry basket in the kitchen", "the living room table", "take the purple towel and put it on the orange plate"),
    ),
    (
        "Lay the blue towel from the kitchen pantry basket on the red plate on the table in the lounge",
        _two("the kitchen pantry basket", "the table in the living room", "lay the blue towel on the red plate"),
    ),
    (
        "get the green towel out of the kitchen's pantry basket and place it onto the yellow plate on the living room's table",
        _two("the kitchen pantry basket", "the living room table", "get the green towel and place it onto the yellow plate"),
    ),
    (
        "Pick the white towel up from the kitchen pantry basket and put it on the black plate on the living room table",
        _two("the kitchen pantry basket", "the living room table", "pick the white towel up and put it on the black plate"),
    ),
    (
        "Move the red towel from the pantry to the blue plate on the living room table, thank you",
        _two("the pantry", "the living room table", "move the red towel to the blue plate"),
    ),
    (
        "First pack the red blocks on the bedroom sofa into the brown box, and after that put the pentagon on the living room carpet into the brown box on the balcony bed",
        [("the bedroom sofa", "pack the red blocks into the brown box"), ("the living room carpet", "put the pentagon into the brown box"), ("the balcony bed", "put the pentagon into the brown box")],
    ),
    (
        "stack the green cups from the living room carpet in the living room corner, and then toss the food boxes on the office room desk into the grey trash bin in the corner",
        [("the living room carpet", "stack the green cups"), ("the living room corner", "stack the green cups"), ("the office room desk", "toss the food boxes into the grey trash bin"), ("the corner", "toss the food boxes into the grey trash bin")],
    ),
]

# Issue 22 (the parser knows no benchmark): everyday instructions in homes other than the
# benchmark's, written before the place grammar of issue 22 was run on them and not used to change
# it; its rate is measured (benchmarks/parser_paraphrases.py), not tuned.
HELD_OUT_22: list[tuple[str, list[tuple[str, str]]]] = [
    (
        "put the remote from the coffee table onto the tv stand in the living room",
        _two("the coffee table", "the tv stand in the living room", "put the remote"),
    ),
    (
        "move the books from the night stand to the shelf by the window",
        _two("the night stand", "the shelf by the window", "move the books"),
    ),
    (
        "Please put the socks lying on the bedroom floor into the laundry basket next to the wardrobe",
        _two("the bedroom floor", "next to the wardrobe", "put the socks into the laundry basket"),
    ),
    (
        "take the mugs off the kitchen counter and put them in the sink",
        _two("the kitchen counter", "the sink", "take the mugs"),
    ),
    (
        "pack the toys from the play mat in the kids room into the toy box",
        [("the play mat in the kids room", "pack the toys into the toy box")],
    ),
    (
        "stack the plates from the dining table on the kitchen counter",
        _two("the dining table", "the kitchen counter", "stack the plates"),
    ),
    (
        "bring the water bottle from the desk in the study to the bedside table in the bedroom",
        _two("the desk in the office room", "the bedside table in the bedroom", "bring the water bottle"),
    ),
    (
        "put the shoes by the front door onto the shoe rack",
        _two("by the front door", "the shoe rack", "put the shoes"),
    ),
    (
        "Could you put the blanket from the couch in the lounge on the armchair by the fireplace?",
        _two("the couch in the living room", "the armchair by the fireplace", "put the blanket"),
    ),
    (
        "put the red blocks from the sofa into the blue bowl on the end table next to the sofa",
        _two("the sofa", "the end table next to the sofa", "put the red blocks into the blue bowl"),
    ),
]
