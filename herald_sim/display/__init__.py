"""
Display geometry of the ship, its deck water and the sea, for the 3-D markers (numpy only).

Not physics: the shapes the model's state is drawn with (``ship``: the hull from the
configuration's dimensions; ``scene``: the deck water).  The water body itself is the
model's exact box-deck solution.
"""
