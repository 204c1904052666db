"""``python -m gsh_lab`` is the same as the ``gsh-lab`` command."""

from gsh_lab.cli import main

if __name__ == "__main__":
    main()
