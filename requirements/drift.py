"""Print the packages whose installed version differs from requirements/lock.txt (name, lock -> now)."""
import sys
from importlib import metadata
from pathlib import Path


def main(lock: str) -> int:
    changed = []
    for line in Path(lock).read_text().splitlines():
        if not line or line.startswith("#") or "==" not in line:
            continue
        name, pinned = (part.strip() for part in line.split("==", 1))
        try:
            now = metadata.version(name)
        except metadata.PackageNotFoundError:
            now = "absent"
        if now != pinned:
            changed.append(f"{name} {pinned} -> {now}")
    print("changed since the lock: " + ("; ".join(changed) if changed else "nothing"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "requirements/lock.txt"))
