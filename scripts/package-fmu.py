#!/usr/bin/env python3
"""Packs railwear.fmu: modelDescription.xml, binaries/x86_64-linux/railwear.so
and documentation/index.html, written under a temporary name and renamed.

usage: package-fmu.py MODEL_DESCRIPTION.xml LIBRARY.so DOCS.md OUT.fmu
"""
import html
import os
import sys
import zipfile


def main() -> None:
    description, library, docs, out = sys.argv[1:5]
    tmp = out + ".tmp"
    with open(docs, encoding="utf-8") as f:
        page = "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>railwear.fmu</title></head>" \
               "<body><pre>" + html.escape(f.read()) + "</pre></body></html>\n"
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.write(description, "modelDescription.xml")
        z.write(library, "binaries/x86_64-linux/railwear.so")
        z.writestr("documentation/index.html", page)
    os.replace(tmp, out)


if __name__ == "__main__":
    main()
