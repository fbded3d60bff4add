"""A log line as rclpy prints it, for what is logged without rcutils: the Cyclone DDS runtime's lines, and the
rclpy runtime's last ones once a signal has shut its context (and /rosout) down."""

import os
import time


def console_line(level: str, name: str, text: str) -> str:
    """``RCUTILS_CONSOLE_OUTPUT_FORMAT``, by default ``[{severity}] [{time}] [{name}]: {message}``, so both
    runtimes' logs read (and grep) alike."""
    fields = {"severity": level.upper(), "time": f"{time.time():.9f}", "name": name, "message": text}
    return _CONSOLE_FORMAT.format_map(_Blank(fields))


class _Blank(dict):
    def __missing__(self, key):            # {function_name}, {line_number}, ...: nothing to say here
        return ""


_CONSOLE_FORMAT = os.environ.get("RCUTILS_CONSOLE_OUTPUT_FORMAT") or "[{severity}] [{time}] [{name}]: {message}"
