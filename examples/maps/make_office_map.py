"""Draws examples/maps/office.pgm: an office floor as a ROS map_server map (office.yaml).

16 x 10 m at 0.05 m per pixel (320 x 200 pixels) inside a 0.5 m band of unknown space (grey 205,
as map_saver writes what the robot never saw): outer walls, a corridor along the middle, four
offices with 1 m doors and desks, a meeting room with a round table, a pillar, and a few chair
legs (single occupied pixels). Occupied 0, free 254. Run it again to redraw; the output is fixed.

    python examples/maps/make_office_map.py
"""

from pathlib import Path

import numpy as np

RES = 0.05  # [m] per pixel
MARGIN = 0.5  # [m] unknown band round the building
W, H = 16.0, 10.0  # [m] the building
FREE, OCC, UNKNOWN = 254, 0, 205


def main() -> None:
    w_px, h_px = round((W + 2 * MARGIN) / RES), round((H + 2 * MARGIN) / RES)
    img = np.full((h_px, w_px), UNKNOWN, dtype=np.uint8)

    def box(x0, y0, x1, y1, value=OCC):  # [m] in the building's frame, y up
        c0, c1 = round((x0 + MARGIN) / RES), round((x1 + MARGIN) / RES)
        r0, r1 = h_px - round((y1 + MARGIN) / RES), h_px - round((y0 + MARGIN) / RES)
        img[max(r0, 0):r1, max(c0, 0):c1] = value

    t = 0.15  # wall thickness [m]
    box(0, 0, W, H, FREE)
    for x0, y0, x1, y1 in [(0, 0, W, t), (0, H - t, W, H), (0, 0, t, H), (W - t, 0, W, H)]:
        box(x0, y0, x1, y1)
    # The corridor runs along y in [4.25, 5.75]; its walls have one 1 m door per office.
    for y in (4.25 - t, 5.75):
        box(0, y, W, y + t)
    for x0 in (1.5, 6.0, 10.5):
        box(x0, 4.25 - t, x0 + 1.0, 4.25, FREE)  # doors to the offices below
    for x0 in (2.5, 9.0, 13.5):
        box(x0, 5.75, x0 + 1.0, 5.75 + t, FREE)  # doors to the rooms above
    # Office partitions below the corridor and above it.
    for x in (4.5, 9.5):
        box(x, t, x + t, 4.25 - t)
    for x in (7.0, 12.0):
        box(x, 5.75 + t, x + t, H - t)
    # Desks (0.7 x 1.4 m) against the walls of the offices below.
    for x0 in (0.4, 3.0, 5.2, 7.6, 10.2, 13.4):
        box(x0, 0.4, x0 + 1.4, 1.1)
    # The meeting room (x in [7.15, 12], top): a round table of radius 0.6 m.
    yy, xx = np.mgrid[0:h_px, 0:w_px]
    cx, cy, r = (9.6 + MARGIN) / RES, h_px - (7.9 + MARGIN) / RES, 0.6 / RES
    img[(xx - cx) ** 2 + (yy - cy) ** 2 <= r * r] = OCC
    # A square pillar in the corridor's widening on the left room, and a bookshelf.
    box(3.4, 7.4, 3.8, 7.8)
    box(0.4, 8.9, 2.6, 9.4)
    box(12.6, 6.3, 13.0, 9.5)
    # Chair legs: single pixels.
    for x, y in [(1.2, 1.5), (1.6, 1.5), (3.8, 1.6), (8.3, 1.55), (11.0, 1.5), (14.1, 1.6)]:
        box(x, y, x + RES, y + RES)
    out = Path(__file__).with_name("office.pgm")
    header = f"P5\n# qann-pipeline example office floor, {RES} m per pixel\n{w_px} {h_px}\n255\n".encode()
    out.write_bytes(header + img.tobytes())
    print(f"wrote {out} ({w_px} x {h_px} pixels)")


if __name__ == "__main__":
    main()
