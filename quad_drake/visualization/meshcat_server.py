"""Starts Drake's Meshcat server on a free localhost port and says where it is."""

from pydrake.geometry import Meshcat, MeshcatParams


def start_meshcat(*, announce: bool = True, port: int = 0) -> Meshcat:
    """A Meshcat server (port 0: any free port). Prints the URL when announce is set."""
    meshcat = Meshcat(MeshcatParams(port=port, host="localhost"))
    if announce:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def wait_for_page(meshcat, *, poll: float = 0.2, timeout: float | None = None) -> bool:
    """Waits until a browser has the Meshcat page open (GetNumActiveConnections() > 0),
    polling every poll [s]; False when timeout [s] passed first (None: wait for ever)."""
    import time

    start = time.monotonic()
    while meshcat.GetNumActiveConnections() == 0:
        if timeout is not None and time.monotonic() - start >= timeout:
            return False
        time.sleep(poll)
    return True
