"""``python -m cbv_cosim``: the ``cbv`` command."""

from cbv_cosim.cli import main

if __name__ == "__main__":
    main()
