"""Texture sets and vision conditions: the one place that decides what each camera shows."""

from __future__ import annotations

from dataclasses import dataclass

TEXTURE_SETS = ("checker", "realistic")

# Camera masks (left, right). A disabled camera is not rendered and yields a zero image.
VISION_CONDITIONS = {
    "full": (True, True),
    "left_eye": (True, False),
    "right_eye": (False, True),
    "blind": (False, False),
}


@dataclass(frozen=True)
class EvalCondition:
    """One column of the paper's evaluation: a texture set and a vision condition."""

    name: str
    texture: str
    vision: str


# The paper's five conditions (Table I): two texture sets with full vision, three vision-loss
# conditions in the training (checker) arena.
EVAL_CONDITIONS = {
    "checker": EvalCondition("checker", "checker", "full"),
    "realistic": EvalCondition("realistic", "realistic", "full"),
    "left_eye": EvalCondition("left_eye", "checker", "left_eye"),
    "right_eye": EvalCondition("right_eye", "checker", "right_eye"),
    "blind": EvalCondition("blind", "checker", "blind"),
}


# The vision-loss study (Fig. 7, Fig. 8): the four vision conditions in the checker arena.
VISION_STUDY = ("checker", "left_eye", "right_eye", "blind")


def camera_mask(vision: str) -> tuple[bool, bool]:
    """Which cameras (left, right) are on under a vision condition."""
    try:
        return VISION_CONDITIONS[vision]
    except KeyError:
        options = ", ".join(VISION_CONDITIONS)
        raise ValueError(
            f"unknown vision condition {vision!r} (expected one of {options})"
        ) from None


def check_texture(texture: str) -> str:
    """``texture`` if it names a texture set, else a one-line ValueError."""
    if texture not in TEXTURE_SETS:
        raise ValueError(
            f"unknown texture set {texture!r} (expected one of {', '.join(TEXTURE_SETS)})"
        )
    return texture
