"""The mission's colours, one place for every picture of it (RGB, 0–255): the Foxglove views
(`views`, as 0–1 floats) and the top-down plots and videos (`picture`) show the same things
in the same colours."""

Colour = tuple[int, int, int]

UNKNOWN: Colour = (128, 128, 128)
FREE: Colour = (255, 255, 255)
OBSTACLE: Colour = (0, 0, 0)
FRONTIER: Colour = (255, 240, 160)
OBSERVER: Colour = (51, 128, 255)
ACTOR: Colour = (255, 153, 26)
OTHER: Colour = (150, 150, 150)  # a robot of no known role
STUCK: Colour = (179, 51, 230)  # purple: alive, but its robot would not move
LOST: Colour = (230, 26, 26)  # red: its process died or went silent
GOAL: Colour = (26, 200, 51)
PATH: Colour = (30, 90, 220)  # planned paths and targets
SEEN: Colour = (26, 217, 26)  # camera: a track seen in this frame
STALE: Colour = (242, 38, 26)  # camera: a track not seen, its pose carried forward
LED: Colour = (255, 230, 0)  # camera: an LED spot found
INK: Colour = (30, 30, 30)  # text, headings and outlines over the floor

ROLES: dict[str, Colour] = {"observer": OBSERVER, "actor": ACTOR}
STATES: dict[str, Colour] = {"stuck": STUCK, "lost": LOST}


def robot(role: str, state: str = "") -> Colour:
    """A robot's fill: purple once stuck, red once lost, else its role's (grey if unknown)."""
    return STATES.get(state) or ROLES.get(role, OTHER)


def unit(colour: Colour) -> tuple[float, float, float]:
    """0–1 floats, as Foxglove's colours are."""
    return colour[0] / 255, colour[1] / 255, colour[2] / 255
