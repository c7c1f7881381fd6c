"""The real soccer server: build rcssserver and the keepaway-0.6 player, run games, read their logs.

Issue 15 ("Validation against the real soccer server"). Optional and never run in CI: it needs
a C++ tool chain, the rcssserver-19.0.0 and keepaway-0.6 sources (which are not part of this
repository; `build` takes their folders as arguments and applies its own edits to a copy), and
Linux network namespaces (`unshare -n`) to run games side by side on fixed ports.

    python -m keepaway_bench.validation.build server_src=DIR player_src=DIR prefix=DIR
    keepaway_bench.validation.server.play_real(prefix, episodes=300, out=DIR)
"""
