"""``python -m cbv_cosim``: the ``cbv`` command."""

from .cli import main

if __name__ == "__main__":
    main()
