//! A backend that replays hand-written tracks: SUMO-free tests of extraction.
