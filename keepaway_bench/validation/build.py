"""Build rcssserver and the keepaway-0.6 player into a prefix (issue 15, optional, never in CI).

    python -m keepaway_bench.validation.build server_src=DIR player_src=DIR prefix=DIR \
        [jobs=2] [optimise=true] [stock=false] [server=true]

`server_src` is an rcssserver work tree (tag rcssserver-19.0.0, CMake); `player_src` is the
keepaway-0.6 tree as kept in tjpalmer/keepaway (its `player/` folder, or the folder itself).
Neither is edited: the player is copied into `<prefix>/build/` and the say-buffer fix (issue
15) is applied to the copy. Every compile runs under `nice -n 19`. Binaries go to
`<prefix>/bin` (`rcssserver`, `keepaway_player`, and with `stock=true` also the unfixed
`keepaway_player_stock`), the record of what was built to `<prefix>/build.json`, each step's
output to `<prefix>/logs/<step>.log`. `server=false` rebuilds only the players (the prefix must
already hold bin/rcssserver).
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

from ..atomic import write_atomic
from ..options import bool_option, int_option, parse_options
from ..task import ConfigError

#: The tools the two builds need, and the Debian packages that provide them.
TOOLS: dict[str, str] = {"g++": "g++", "make": "make", "cmake": "cmake", "flex": "flex", "bison": "bison"}
BOOST_HEADER = Path("/usr/include/boost/version.hpp")

#: The say-buffer fix (issue 15): three buffers for the 10-character say message are exactly
#: MAX_SAY_MSG (10) characters long; a 10-character message puts its NUL past the end, which on
#: g++ 12 / x86-64 truncates that cycle's command line (the server rejects it as illegal and the
#: cycle's kick/dash/turn, turn_neck and say are lost). Each buffer gets one more character,
#: copies take at most MAX_SAY_MSG characters and always terminate.
#: Entries: file -> [(regex that must match exactly once, literal replacement text)].
SAY_FIX: dict[str, list[tuple[str, str]]] = {
    "KeepawayPlayer.cc": [
        (r"char\s+strMsg\[\s*MAX_SAY_MSG\s*\]\s*;", "char strMsg[MAX_SAY_MSG + 1];"),
        (r"strcpy\(\s*strMsg\s*,\s*myencoder\.getEncodedStr\(\)\.c_str\(\)\s*\)\s*;",
         "strncpy( strMsg, myencoder.getEncodedStr().c_str(), MAX_SAY_MSG );"
         " strMsg[MAX_SAY_MSG] = '\\0';"),
    ],
    "WorldModel.h": [
        (r"(?<=char)\s+m_strCommunicate\[\s*MAX_SAY_MSG\s*\]\s*;", " m_strCommunicate[MAX_SAY_MSG + 1];"),
    ],
    "WorldModel.cc": [
        (r"strncpy\(\s*m_strCommunicate\s*,\s*str\s*,\s*MAX_SAY_MSG\s*\)\s*;",
         "strncpy( m_strCommunicate, str, MAX_SAY_MSG ); m_strCommunicate[MAX_SAY_MSG] = '\\0';"),
    ],
    "ActHandler.cc": [
        (r"char\s+strComm\[\s*MAX_SAY_MSG\s*\]\s*;\s*strcpy\(\s*strComm\s*,\s*WM->getCommunicationString\(\)\s*\)\s*;",
         "char strComm[MAX_SAY_MSG + 1];\n"
         "  strncpy( strComm, WM->getCommunicationString(), MAX_SAY_MSG ); strComm[MAX_SAY_MSG] = '\\0';"),
    ],
}


class BuildError(RuntimeError):
    """A build failure, reported as one line."""


def apply_edits(text: str, edits: list[tuple[str, str]], name: str) -> str:
    """Apply each (pattern, replacement) to `text`; each pattern must match exactly once.

    Raises BuildError naming `name` and the pattern when it matches zero or several times, so a
    source that differs from keepaway-0.6 fails loudly instead of building unfixed.
    """
    for pattern, repl in edits:
        text, n = re.subn(pattern, lambda _m, r=repl: r, text)  # literal: no \\0 or \\1 templates
        if n != 1:
            raise BuildError(f"say-buffer fix: {name}: expected exactly one match of {pattern!r}, found {n}")
    return text


def apply_say_fix(player_dir: Path) -> list[str]:
    """Apply SAY_FIX in place to the files of a player source folder (a copy); returns the files edited."""
    new: dict[Path, str] = {}
    for fname, edits in SAY_FIX.items():
        p = player_dir / fname
        if not p.is_file():
            raise BuildError(f"say-buffer fix: {p} not found")
        new[p] = apply_edits(p.read_text(encoding="latin-1"), edits, fname)
    for p, text in new.items():  # write only once every edit has matched
        p.write_text(text, encoding="latin-1")
    return sorted(SAY_FIX)


def missing_tools() -> list[str]:
    """The tools (and boost headers) not found on this machine."""
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if not BOOST_HEADER.is_file():
        missing.append("boost headers")
    return missing


def check_tools() -> None:
    """One-line error naming the missing tools and the apt packages that provide them."""
    missing = missing_tools()
    if missing:
        pkgs = sorted({TOOLS.get(t, "libboost-all-dev") for t in missing})
        raise BuildError(f"missing build tools: {', '.join(missing)}; install with: apt-get install {' '.join(pkgs)}")


def server_dir(path: Path) -> Path:
    """The rcssserver source folder (CMakeLists.txt with project(RCSSServer ...))."""
    cm = path / "CMakeLists.txt"
    if not path.is_dir():
        raise BuildError(f"server_src={path}: not a folder")
    if not cm.is_file() or "project(RCSSServer" not in cm.read_text(errors="replace"):
        raise BuildError(f"server_src={path}: not an rcssserver source tree (no CMakeLists.txt with project(RCSSServer))")
    return path


def player_dir(path: Path) -> Path:
    """The keepaway player folder: `path` itself or `path/player` (KeepawayPlayer.cc and Makefile)."""
    if not path.is_dir():
        raise BuildError(f"player_src={path}: not a folder")
    for d in (path, path / "player"):
        if (d / "KeepawayPlayer.cc").is_file() and (d / "Makefile").is_file():
            return d
    raise BuildError(f"player_src={path}: not a keepaway player source tree (no KeepawayPlayer.cc and Makefile)")


def _git(src: Path, *args: str) -> str | None:
    try:
        r = subprocess.run(["git", "-C", str(src), *args], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return r.stdout.strip() if r.returncode == 0 and r.stdout.strip() else None


def _step(name: str, cmd: list[str], cwd: Path, logs: Path, env: dict[str, str] | None = None) -> None:
    """Run one build step under `nice -n 19`, output to logs/<name>.log; one-line error on failure."""
    log = logs / f"{name}.log"
    with open(log, "w") as f:
        f.write("$ " + " ".join(cmd) + f"\n# cwd {cwd}\n")
        f.flush()
        r = subprocess.run(["nice", "-n", "19", *cmd], cwd=cwd, stdout=f, stderr=subprocess.STDOUT,
                           env={**os.environ, **(env or {})})
    if r.returncode != 0:
        raise BuildError(f"build step {name!r} failed (exit {r.returncode}); see {log}")


def _build_player(src: Path, dest: Path, fix: bool, optimise: bool, jobs: int, logs: Path, step: str) -> list[str]:
    """Copy the player source to `dest`, apply the fix when asked, and make keepaway_player."""
    if dest.exists():
        shutil.rmtree(dest)
    shutil.copytree(src, dest, ignore=shutil.ignore_patterns("*.o", "keepaway_player", "*.so"))
    fixed = apply_say_fix(dest) if fix else []
    make = ["make", f"-j{jobs}", "keepaway_player"] + (["CFLAGS_OPT=-O2"] if optimise else [])
    _step(step, make, dest, logs)
    return fixed


def build(server_src: Path, player_src: Path, prefix: Path, jobs: int = 2, optimise: bool = True,
          stock: bool = False, server: bool = True) -> dict:
    """Configure, build and install rcssserver and keepaway_player into `prefix`; returns build.json's content.

    With `server=False` only the players are (re)built; `<prefix>/bin/rcssserver` must already exist.
    """
    ssrc = server_dir(server_src.resolve())  # the arguments first: a wrong folder is named before missing tools
    psrc = player_dir(player_src.resolve())
    check_tools()
    prefix = prefix.resolve()
    logs, bdir, bin_dir = prefix / "logs", prefix / "build", prefix / "bin"
    for d in (logs, bdir, bin_dir):
        d.mkdir(parents=True, exist_ok=True)
    t0 = time.time()

    sbuild = bdir / "rcssserver"
    if not server and not (bin_dir / "rcssserver").is_file():
        raise BuildError(f"server=false needs {bin_dir / 'rcssserver'} from an earlier build (or a copy)")
    cache = sbuild / "CMakeCache.txt"
    if server and cache.is_file() and f"CMAKE_HOME_DIRECTORY:INTERNAL={ssrc}\n" not in cache.read_text(errors="replace"):
        shutil.rmtree(sbuild)  # configured from another source folder: cmake would refuse it
    if server:
        sbuild.mkdir(exist_ok=True)
        _step("server-configure", ["cmake", "-S", str(ssrc), "-B", str(sbuild), "-DCMAKE_BUILD_TYPE=Release",
                                   f"-DCMAKE_INSTALL_PREFIX={prefix}", f"-DCMAKE_INSTALL_RPATH={prefix / 'lib'}"],
              sbuild, logs)
        _step("server-build", ["cmake", "--build", str(sbuild), "-j", str(jobs)], sbuild, logs)
        _step("server-install", ["cmake", "--install", str(sbuild)], sbuild, logs)
    if not (bin_dir / "rcssserver").is_file():
        raise BuildError(f"build step 'server-install' did not install {bin_dir / 'rcssserver'}; see {logs / 'server-install.log'}")

    fixed = _build_player(psrc, bdir / "keepaway-player", True, optimise, jobs, logs, "player-build")
    shutil.copy2(bdir / "keepaway-player" / "keepaway_player", bin_dir / "keepaway_player")
    if stock:
        _build_player(psrc, bdir / "keepaway-player-stock", False, optimise, jobs, logs, "player-stock-build")
        shutil.copy2(bdir / "keepaway-player-stock" / "keepaway_player", bin_dir / "keepaway_player_stock")

    cxx = subprocess.run(["g++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    info = {
        "server_src": str(ssrc),
        "server_commit": _git(ssrc, "rev-parse", "HEAD"),
        "server_tag": _git(ssrc, "describe", "--tags", "--exact-match"),
        "server_version": re.search(r"project\(RCSSServer VERSION ([0-9.]+)\)",
                                    (ssrc / "CMakeLists.txt").read_text()).group(1),
        "player_src": str(psrc),
        "player_commit": _git(psrc, "rev-parse", "HEAD"),
        "compiler": cxx,
        "server_flags": "CMAKE_BUILD_TYPE=Release",
        "server_built": server,
        "player_flags": "-Dlinux -rdynamic -g -Wall" + (" -O2" if optimise else ""),
        "say_fix": {"applied_to": fixed, "what": "say buffers MAX_SAY_MSG+1 long; copy at most MAX_SAY_MSG; always NUL-terminate"},
        "stock_player": "bin/keepaway_player_stock (no say fix)" if stock else None,
        "built_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "build_seconds": round(time.time() - t0, 1),
    }
    write_atomic(prefix / "build.json", lambda tmp: tmp.write_text(json.dumps(info, indent=2) + "\n"))
    return info


def main(argv: list[str] | None = None) -> int:
    """Command line: key=value arguments (keepaway_bench/options.py; server_src, player_src, prefix required)."""
    try:
        opts = parse_options(sys.argv[1:] if argv is None else argv,
                             {"jobs": "2", "optimise": "true", "stock": "false", "server": "true"}, "build",
                             required={"server_src": "DIR", "player_src": "DIR", "prefix": "DIR"})
        info = build(Path(opts["server_src"]), Path(opts["player_src"]), Path(opts["prefix"]),
                     int_option("build", "jobs", opts["jobs"], lo=1), bool_option("build", "optimise", opts["optimise"]),
                     bool_option("build", "stock", opts["stock"]), bool_option("build", "server", opts["server"]))
    except (BuildError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"built into {Path(opts['prefix']).resolve()} in {info['build_seconds']} s; see build.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
