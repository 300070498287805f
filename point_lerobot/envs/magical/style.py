"""MAGICAL's palette (RGB), so frames look like the original benchmark's."""

COLOURS = {
    "green": ((195, 208, 130), (183, 198, 105)),
    "blue": ((135, 185, 211), (110, 170, 202)),
    "red": ((245, 129, 165), (243, 94, 141)),
    "yellow": ((254, 213, 123), (254, 201, 86)),
}
"""Block colour name -> (fill, outline)."""

GOAL_FILL = {
    "green": (224, 231, 191),
    "blue": (196, 220, 233),
    "red": (250, 192, 210),
    "yellow": (254, 234, 189),
}
ROBOT_FILL, ROBOT_OUTLINE = (162, 163, 175), (144, 145, 159)
FINGER_FILL, FINGER_OUTLINE = (128, 129, 143), (105, 106, 120)
EYE_WHITE, PUPIL = (255, 255, 255), (30, 30, 30)
BACKGROUND, ARENA = (231, 231, 234), (255, 255, 255)
