"""``python -m evstereo.train ...`` = ``evstereo train ...`` (for ``torchrun -m evstereo.train``)."""

import sys

from evstereo.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
