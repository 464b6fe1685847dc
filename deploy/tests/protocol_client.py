"""A third-party client of the teleoperation wire, written from docs/protocol.md alone: it reads
the page's tables (the version, the messages by kind, the structs, the enums) and decodes payloads
by them. Python's standard library only.

    protocol_client.py docs/protocol.md payloads.json decoded.json

payloads.json: [{"key": ..., "hex": ...}, ...] (the raw payloads, as captured off Zenoh or
encoded by a test). decoded.json: one entry per payload, {"key", "kind", "message", "fields"} or
{"key", "error"}. Exits 1 when the page cannot be read as a protocol, or when a payload does not
decode (the reason is in decoded.json and on stderr).
"""
import json
import re
import struct
import sys


def cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def tables(text):
    """Every markdown table as (header cells, rows of cells)."""
    out, cur = [], None
    for line in text.splitlines():
        if line.startswith("|"):
            row = cells(line)
            if cur is None:
                cur = (row, [])
                out.append(cur)
            elif not all(set(c) <= set("-: ") for c in row):
                cur[1].append(row)
        else:
            cur = None
    return out


def split_top(s, sep=";"):
    """Split at `sep` outside parentheses and backticks."""
    parts, depth, tick, buf = [], 0, False, ""
    for ch in s:
        if ch == "`":
            tick = not tick
        elif not tick and ch == "(":
            depth += 1
        elif not tick and ch == ")":
            depth -= 1
        if ch == sep and depth == 0 and not tick:
            parts.append(buf)
            buf = ""
        else:
            buf += ch
    parts.append(buf)
    return [p.strip() for p in parts if p.strip()]


FIELD = re.compile(r"^`(\w+)`\s+(\S+)")


def fields(body):
    """[(name, type)] of a body column: items '`name` TYPE (comment)' separated by ';'."""
    out = []
    for item in split_top(body):
        m = FIELD.match(item)
        if not m:
            raise ValueError(f"cannot read the field {item!r}")
        out.append((m[1], m[2]))
    return out


class Page:
    def __init__(self, text):
        m = re.search(r"\[version: u8 = (\d+)\]", text)
        if not m:
            raise ValueError("the page states no protocol version ([version: u8 = N])")
        self.version = int(m[1])
        self.messages, self.structs, self.enums = {}, {}, {}
        for head, rows in tables(text):
            if head[:2] == ["kind", "message"]:
                for r in rows:
                    self.messages[int(r[0])] = (r[1].strip("`"), fields(r[2]))
            elif head[0] == "struct":
                for r in rows:
                    self.structs[r[0].strip("`")] = fields(r[1])
            elif head[0] == "enum":
                for r in rows:
                    variants = {}
                    for v in split_top(r[1], ","):
                        vm = re.match(r"^(\d+) `(\w+)`", v)
                        if not vm:
                            raise ValueError(f"cannot read the variant {v!r} of {r[0]}")
                        variants[int(vm[1])] = vm[2]
                    self.enums[r[0].strip("`")] = variants
        if not self.messages:
            raise ValueError("the page has no table of messages by kind")


class Reader:
    def __init__(self, page, data):
        self.page, self.b, self.i = page, data, 0

    def take(self, n):
        if self.i + n > len(self.b):
            raise ValueError(f"the payload ends at byte {len(self.b)}, {n} more wanted at {self.i}")
        out = self.b[self.i : self.i + n]
        self.i += n
        return out

    def varint(self):
        v, shift = 0, 0
        while True:
            byte = self.take(1)[0]
            v |= (byte & 0x7F) << shift
            if not byte & 0x80:
                return v
            shift += 7
            if shift > 63:
                raise ValueError("a varint longer than 64 bits")

    def f64(self):
        return struct.unpack("<d", self.take(8))[0]

    def value(self, ty):
        if ty == "varint":
            return self.varint()
        if ty == "bool":
            b = self.take(1)[0]
            if b > 1:
                raise ValueError(f"bool byte {b}")
            return b == 1
        if ty == "f64":
            return self.f64()
        if ty == "[f64]":
            return [self.f64() for _ in range(self.varint())]
        if ty.endswith("?"):
            b = self.take(1)[0]
            if b > 1:
                raise ValueError(f"option byte {b}")
            return self.value(ty[:-1]) if b == 1 else None
        m = re.match(r"^(\d+)×(\w+)$", ty)
        if m:
            return [self.value(m[2]) for _ in range(int(m[1]))]
        if ty in self.page.enums:
            k = self.varint()
            if k not in self.page.enums[ty]:
                raise ValueError(f"{ty} index {k} is not a variant")
            return self.page.enums[ty][k]
        if ty in self.page.structs:
            return {name: self.value(t) for name, t in self.page.structs[ty]}
        raise ValueError(f"the page names no type {ty!r}")


def decode(page, data):
    if len(data) < 2:
        raise ValueError(f"{len(data)} bytes: no version and kind")
    if data[0] != page.version:
        raise ValueError(f"version {data[0]}, the page says {page.version}")
    if data[1] not in page.messages:
        raise ValueError(f"kind {data[1]} is not on the page")
    name, body = page.messages[data[1]]
    r = Reader(page, data)
    r.i = 2
    out = {f: r.value(t) for f, t in body}
    if r.i != len(data):
        raise ValueError(f"{name}: {len(data) - r.i} bytes after the last field")
    return data[1], name, out


def main(doc, payloads, result):
    page = Page(open(doc, encoding="utf-8").read())
    items = json.load(open(payloads))
    out, bad = [], 0
    for it in items:
        try:
            kind, name, f = decode(page, bytes.fromhex(it["hex"]))
            out.append({"key": it["key"], "kind": kind, "message": name, "fields": f})
        except ValueError as e:
            bad += 1
            out.append({"key": it["key"], "error": str(e)})
            print(f"{it['key']}: {e}", file=sys.stderr)
    json.dump(out, open(result, "w"))
    kinds = sorted({o["message"] for o in out if "message" in o})
    print(f"decoded {len(out) - bad} of {len(out)} payloads from the page alone (version {page.version}): {', '.join(kinds)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
