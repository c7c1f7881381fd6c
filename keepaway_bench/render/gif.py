"""An animated GIF of a replay, drawn with Pillow on a fixed palette (exact colours, small files)."""

from __future__ import annotations

import math
from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

from . import scene
from .replay import Replay

_ORDER = ("background", "field", "line", "keeper", "taker", "ball", "outline", "highlight", "banner", "text", "dim")
_IX = {name: i for i, name in enumerate(_ORDER)}
_PALETTE = [v for name in _ORDER for v in scene.COLOURS[name]]

WIDTH = 520  # pixels; the height follows the view's aspect
BANNER_H = 58
PLAYER_R = 9  # pixels: players are drawn larger than their 0.3 m
BALL_R = 4


def frames(replay: Replay, width: int = WIDTH) -> list[Image.Image]:
    """One palette image per frame."""
    hx, hy = scene.view(replay)
    s = (width - 20) / (2 * hx)  # pixels per metre
    h_field = int(round(2 * hy * s)) + 20
    height = BANNER_H + h_field
    cx, cy = width / 2, BANNER_H + h_field / 2
    n = replay.task.keepers
    font = ImageFont.load_default(size=13)
    small = ImageFont.load_default(size=11)

    def px(x: float, y: float) -> tuple[float, float]:
        return cx + x * s, cy + y * s

    # the static part: pitch, region, banner
    base = Image.new("P", (width, height), _IX["background"])
    base.putpalette(_PALETTE)
    d = ImageDraw.Draw(base)
    L, W = replay.task.length, replay.task.width
    x0, y0 = px(-L / 2, -W / 2)
    x1, y1 = px(L / 2, W / 2)
    d.rectangle([x0, y0, x1, y1], fill=_IX["field"], outline=_IX["line"], width=2)
    d.rectangle([0, 0, width, BANNER_H - 1], fill=_IX["banner"])
    d.text((8, 4), replay.title(), fill=_IX["text"], font=font)

    at = replay.decisions_at()
    last = scene.last_decision(replay)
    out = []
    for i in range(replay.frames):
        im = base.copy()
        d = ImageDraw.Draw(im)
        d.text((8, 21), scene.time_line(replay, i), fill=_IX["text"], font=font)
        text, now = scene.decision_line(replay, i, at, last)
        if i == replay.frames - 1:
            text = f"{text}; {scene.end_line(replay)}"
        d.text((8, 38), text, fill=_IX["highlight"] if now else _IX["dim"], font=font)
        pl = replay.players[i]
        j = int(last[i])
        recent = at[j] if j >= 0 and i - j < scene.RECENT else []
        for dec in recent:  # the pass line, under the players
            if dec.receiver >= 0:
                d.line([px(pl[dec.keeper, 0], pl[dec.keeper, 1]), px(pl[dec.receiver, 0], pl[dec.receiver, 1])],
                       fill=_IX["highlight"], width=2)
        for p in range(pl.shape[0]):
            x, y = px(pl[p, 0], pl[p, 1])
            keeper = p < n
            if keeper and any(dec.keeper == p for dec in recent):
                r = PLAYER_R + (5 if j == i else 3)
                d.ellipse([x - r, y - r, x + r, y + r], fill=_IX["highlight"])
            d.ellipse([x - PLAYER_R, y - PLAYER_R, x + PLAYER_R, y + PLAYER_R],
                      fill=_IX["keeper" if keeper else "taker"], outline=_IX["outline"])
            a = math.radians(pl[p, 4])
            d.line([x + PLAYER_R * math.cos(a) * 0.4, y + PLAYER_R * math.sin(a) * 0.4,
                    x + PLAYER_R * math.cos(a) * 1.6, y + PLAYER_R * math.sin(a) * 1.6], fill=_IX["outline"], width=2)
            label = str(p + 1 if keeper else p - n + 1)
            d.text((x, y), label, fill=_IX["text"], font=small, anchor="mm")
        bx, by = px(replay.ball[i, 0], replay.ball[i, 1])
        d.ellipse([bx - BALL_R, by - BALL_R, bx + BALL_R, by + BALL_R], fill=_IX["ball"], outline=_IX["outline"])
        out.append(im)
    return out


def write_gif(replay: Replay, path: Path, fps: float = 10.0) -> int:
    """Write the animated GIF (looping; the last frame held 2 s) to ``path``; returns its size in bytes."""
    ims = frames(replay)
    ms = max(20, int(round(1000.0 / fps / 10.0)) * 10)  # GIF delays are in 1/100 s
    durations = [ms] * len(ims)
    durations[-1] = max(ms, 2000)
    with open(path, "wb") as f:
        ims[0].save(f, format="GIF", save_all=True, append_images=ims[1:], duration=durations, loop=0)
    return Path(path).stat().st_size
