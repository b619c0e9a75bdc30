"""Building blocks of the procedural training art (:mod:`signscene.signs.symbol_art`)."""
