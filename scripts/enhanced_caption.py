"""Reading the enhanced part of a caption ("During the process, the person moves to the east,
then the north, ..., the person looks ..., his left forearm ...") back into status labels, as
semboost-enhance's combiner writes it (semboost-enhance/src/caption.rs). Shared by
scripts/status-coverage.py and scripts/control-table.py."""
import re

MARK = " During the process, "
COMPASS = ["north", "north east", "east", "south east", "south", "south west", "west", "north west"]
PREFIXES = ["the person keeps looking ", "the person looks ", "his left forearm keeps at ",
            "his left forearm keeps ", "his left forearm moves to "]


def statuses(caption):
    """(travel, head, forearm) clauses of an enhanced caption, or None for a plain one."""
    caption = caption.split("#", 1)[0]
    if MARK not in caption:
        return None
    enhanced = caption.split(MARK, 1)[1].rstrip(".")
    head_at = enhanced.find("the person look")
    if head_at < 0:
        head_at = enhanced.find("the person keeps looking")
    arm_at = enhanced.find("left forearm")
    arm_at = enhanced.rfind(",", 0, arm_at) if arm_at >= 0 else -1
    travel = enhanced[:head_at].strip(" ,") if head_at >= 0 else enhanced
    head = enhanced[head_at:arm_at].strip(" ,") if head_at >= 0 and arm_at > head_at else ""
    arm = enhanced[arm_at:].strip(" ,") if arm_at >= 0 else ""
    return travel, head, arm


def legs(travel):
    """Compass directions of the travel legs, in order, and whether the clip ends in place."""
    found = []
    for part in re.split(r", (?:then|finally) ", travel):
        match = re.search(
            r"(?:moves to )?the (north east|north west|south east|south west|north|south|east|west)$",
            part)
        if match:
            found.append(match.group(1))
    return found, "stays in place" in travel


def labels(clause):
    """The status labels of a head or forearm clause, in order ("forward", "left front up"):
    the `, then` / `, finally` sequence, repeats joined by commas before `repeatly`, a held
    status ending in `all the time`."""
    for prefix in PREFIXES:
        if clause.startswith(prefix):
            clause = clause[len(prefix):]
            break
    clause = clause.removesuffix(" all the time")
    found = []
    for item in clause.split(", "):
        item = item.removeprefix("then ").removeprefix("finally ").removesuffix(" repeatly")
        if item:
            found.append(item)
    return found


def compass_gap(a, b):
    """Steps of 45° between two compass words (0..4)."""
    k = abs(COMPASS.index(a) - COMPASS.index(b)) % 8
    return min(k, 8 - k)
