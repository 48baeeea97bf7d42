#!/usr/bin/env python3
"""Before/after pictures of `whorl figures`, side by side, figure by figure.

    tools/before_after.py BEFORE_DIR AFTER_DIR OUT.png [--width W] [--only 10.1,10.11]

Each row is one figure: the picture from BEFORE_DIR on the left, the one from AFTER_DIR on
the right, both scaled (area average) to half of W, with a label strip above. Reads and
writes 8-bit RGB PNGs with the standard library only (zlib), so it needs no packages.
    tools/before_after.py --crop IN.png X Y W H ZOOM OUT.png
writes a nearest-neighbour enlargement of one region (for looking at pixels).
"""
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, w, h = 8, b"", 0, 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and ctype == 2, f"{path}: only 8-bit RGB"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * 3
    out = bytearray(h * stride)
    prev = bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - 3] if i >= 3 else 0
            b = prev[i]
            c = prev[i - 3] if i >= 3 else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return w, h, out


def write_png(path, w, h, rgb):
    raw = b"".join(b"\x00" + bytes(rgb[y * w * 3:(y + 1) * w * 3]) for y in range(h))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(
            ">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


def resized(pic, tw, th):
    """Area average of the source pixels each target pixel covers."""
    w, h, rgb = pic
    out = bytearray(tw * th * 3)
    sx, sy = w / tw, h / th
    for y in range(th):
        y0 = min(int(y * sy), h - 1)
        y1 = max(min(int(-(-(y + 1) * sy // 1)), h), y0 + 1)
        for x in range(tw):
            x0 = min(int(x * sx), w - 1)
            x1 = max(min(int(-(-(x + 1) * sx // 1)), w), x0 + 1)
            acc = [0, 0, 0]
            for yy in range(y0, y1):
                row = yy * w * 3
                for xx in range(x0, x1):
                    i = row + xx * 3
                    acc[0] += rgb[i]
                    acc[1] += rgb[i + 1]
                    acc[2] += rgb[i + 2]
            n = (y1 - y0) * (x1 - x0)
            o = (y * tw + x) * 3
            out[o:o + 3] = bytes((v + n // 2) // n for v in acc)
    return tw, th, out


def paste(dst, src, x, y):
    dw, dh, drgb = dst
    sw, sh, srgb = src
    for r in range(min(sh, dh - y)):
        n = min(sw, dw - x) * 3
        t = ((y + r) * dw + x) * 3
        drgb[t:t + n] = srgb[r * sw * 3:r * sw * 3 + n]


# A 3x5 pixel font for the row labels (digits, '.', 'b', and the words BEFORE / AFTER).
FONT = {
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111",
    "3": "111001111001111", "4": "101101111001001", "5": "111100111001111",
    "6": "111100111101111", "7": "111001001001001", "8": "111101111101111",
    "9": "111101111001111", ".": "000000000000010", "b": "100100111101111",
    "B": "110101110101110", "E": "111100110100111", "F": "111100110100100",
    "O": "111101101101111", "R": "110101110101101", "A": "010101111101101",
    "T": "111010010010010", " ": "000000000000000", ":": "000010000010000",
}


def text(dst, s, x, y, k, ink=(235, 235, 230)):
    dw, dh, drgb = dst
    for ch in s:
        g = FONT.get(ch, FONT[" "])
        for i, bit in enumerate(g):
            if bit == "1":
                for yy in range(k):
                    for xx in range(k):
                        px, py = x + (i % 3) * k + xx, y + (i // 3) * k + yy
                        if 0 <= px < dw and 0 <= py < dh:
                            o = (py * dw + px) * 3
                            drgb[o:o + 3] = bytes(ink)
        x += 4 * k


def crop(args):
    src, x, y, w, h, zoom, out = args[0], *map(int, args[1:6]), args[6]
    sw, _, rgb = read_png(src)
    big = bytearray(w * zoom * h * zoom * 3)
    for yy in range(h * zoom):
        for xx in range(w * zoom):
            i = ((y + yy // zoom) * sw + x + xx // zoom) * 3
            o = (yy * w * zoom + xx) * 3
            big[o:o + 3] = rgb[i:i + 3]
    write_png(out, w * zoom, h * zoom, big)


def main(argv):
    if argv and argv[0] == "--crop":
        return crop(argv[1:])
    width, only, pos = 1200, None, []
    it = iter(argv)
    for a in it:
        if a == "--width":
            width = int(next(it))
        elif a == "--only":
            only = next(it).split(",")
        else:
            pos.append(a)
    before, after, out = pos
    ids = only or ["10.1", "10.2", "10.4", "10.5", "10.6", "10.7", "10.8", "10.9",
                   "10.10", "10.11", "10.12", "10.13b"]
    gap, label = 6, 16
    half = (width - 3 * gap) // 2
    rows = []
    for fid in ids:
        pair = []
        for d in (before, after):
            w, h, rgb = read_png(f"{d}/fig-{fid}.png")
            k = min(half / w, 1.0)
            pair.append(resized((w, h, rgb), max(1, round(w * k)), max(1, round(h * k))))
        rows.append((fid, pair))
    total = sum(label + max(p[1] for p in pair) + gap for _, pair in rows) + gap
    sheet = (width, total, bytearray(bytes((18, 18, 21)) * (width * total)))
    y = gap
    for fid, pair in rows:
        text(sheet, fid, gap, y + 3, 2)
        text(sheet, "BEFORE", gap + 60, y + 3, 2, (180, 180, 175))
        text(sheet, "AFTER", 2 * gap + half, y + 3, 2, (180, 180, 175))
        y += label
        for k, p in enumerate(pair):
            paste(sheet, p, gap + k * (half + gap), y)
        y += max(p[1] for p in pair) + gap
    write_png(out, *sheet)


if __name__ == "__main__":
    main(sys.argv[1:])
