"""Starts Drake's Meshcat server on a free localhost port and says where it is."""

from pydrake.geometry import Meshcat, MeshcatParams


def start_meshcat(*, announce: bool = True, port: int = 0) -> Meshcat:
    """A Meshcat server (port 0: any free port). Prints the URL when announce is set."""
    meshcat = Meshcat(MeshcatParams(port=port, host="localhost"))
    if announce:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


START_BUTTON = ("Start (Enter)", "Enter")
"""The page's button (label, key) that starts a teleoperated run: a click proves the page
has its controls, so no key press is lost to a page still loading."""


def wait_for_start(meshcat, *, poll: float = 0.2, timeout: float | None = None) -> bool:
    """Adds START_BUTTON to the page and waits until it is clicked (or its key pressed
    there), polling every poll [s], then removes it; False when timeout [s] passed first
    (None: wait for ever)."""
    import time

    label, key = START_BUTTON
    meshcat.AddButton(label, key)
    start = time.monotonic()
    try:
        while meshcat.GetButtonClicks(label) == 0:
            if timeout is not None and time.monotonic() - start >= timeout:
                return False
            time.sleep(poll)
        return True
    finally:
        meshcat.DeleteButton(label)
