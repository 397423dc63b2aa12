"""``python -m cbv_cosim``: the ``cbv`` command."""

from cbv_cosim.entry import main

if __name__ == "__main__":
    main()
