"""Developer scripts: the example-output snapshot (`examples_snapshot.py`) and the open hand
build (`build_open_hand.py`, needs the `anny` package); not part of the installed package."""
