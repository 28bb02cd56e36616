"""Starts Drake's Meshcat server on a free localhost port and says where it is."""

from pydrake.geometry import Meshcat, MeshcatParams


def start_meshcat(*, announce: bool = True, port: int = 0) -> Meshcat:
    """A Meshcat server (port 0: any free port). Prints the URL when announce is set."""
    meshcat = Meshcat(MeshcatParams(port=port, host="localhost"))
    if announce:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat
