"""Exceptions whose message is the whole story: one line naming the file or key and what was
expected."""


class FlynnError(Exception):
    """Base class for errors reported to the user as a single line (no traceback)."""


class ConfigError(FlynnError):
    """A configuration key is unknown or has a value of the wrong type or range."""


class InputError(FlynnError):
    """An input file is missing, empty, or has a missing/malformed column."""


class OutputError(FlynnError):
    """An output could not be written: the disk is full, or the folder is not writable."""


class DownloadError(FlynnError):
    """A download failed: unreachable server, HTTP error, or checksum mismatch."""


class PenetrationError(FlynnError):
    """The robot went into an obstacle or a wall: the simulation, not the policy, is wrong."""
