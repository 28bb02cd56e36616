"""A batch's progress line: trials done, the success rate so far and the time left."""


def batch_progress(*, done: int, total: int, succeeded: int, elapsed: float) -> str:
    """'k/n done, s/k succeeded (p %), ETA m:ss' (elapsed [s] since the batch began; the
    ETA assumes the remaining trials take as long on average)."""
    remaining = elapsed / done * (total - done) if done else float("nan")
    eta = "?" if remaining != remaining else f"{int(remaining) // 60}:{int(remaining) % 60:02d}"
    return (
        f"{done}/{total} done, {succeeded}/{done} succeeded "
        f"({100 * succeeded / done:.0f} %), ETA {eta}"
    )
