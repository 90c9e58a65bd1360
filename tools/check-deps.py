#!/usr/bin/env python3
"""Does tools/ensure-deps.sh list every Debian package the build touches?

A fresh machine installs DEB_PACKAGES with --no-install-recommends, so it
gets their Depends closure and nothing more. This script compiles and links
one small program per toolchain set-up the build uses (the AVR image, the
sanitized cmocka tests, the libFuzzer target, the simavr board), asks each
tool which files it opened (`-H` for headers, `-Wl,--trace` for the linker's
inputs, `-v` for the programs the driver ran), adds the programs and data
files the Makefile and tests call, and asks dpkg which package owns each.
Every owner must be in the closure; the ones that are not are printed, and
the exit status is 1.

    tools/check-deps.py          # prints the owners outside the closure, if any
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BOOTLOADER = Path("/usr/share/arduino/hardware/arduino/avr/bootloaders/atmega/"
                  "ATmegaBOOT_168_atmega328.hex")
PROGRAMS = ("make", "cc", "gcc", "clang", "avr-gcc", "avr-objcopy", "avr-size",
            "avrdude", "pkg-config")

PROBES = {
    "avr image": (["avr-gcc", "-mmcu=atmega328p", "-Os", "-flto", "-std=c11"],
                  "#include <avr/io.h>\n#include <avr/interrupt.h>\n#include <math.h>\n"
                  "int main(void){volatile float f=2.0f; DDRB=(unsigned char)sqrtf(f);"
                  " return 0;}\n", ["-lm"]),
    "cmocka tests": (["cc", "-std=c11", "-fsanitize=address,undefined"],
                     "#include <stdarg.h>\n#include <stddef.h>\n#include <stdint.h>\n"
                     "#include <setjmp.h>\n#include <cmocka.h>\n#include <math.h>\n"
                     "static void t(void **s){(void)s; assert_true(1);}\n"
                     "int main(void){const struct CMUnitTest ts[]={cmocka_unit_test(t)};"
                     " return cmocka_run_group_tests(ts,NULL,NULL);}\n",
                     ["-lcmocka", "-lm"]),
    "fuzz target": (["clang", "-std=c11", "-fsanitize=fuzzer,address,undefined"],
                    "#include <stddef.h>\n#include <stdint.h>\n"
                    "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n)"
                    "{(void)d; (void)n; return 0;}\n", []),
    # the in-process libraries (mk/inprocess.mk: libblackbox-APP.so, libmoonsim.so)
    "shared library": (["cc", "-std=c11", "-D_POSIX_C_SOURCE=200809L", "-fPIC", "-shared",
                        "-Wl,-Bsymbolic", "-Wl,-z,defs"],
                       "#include <math.h>\n#include <stdint.h>\n#include <string.h>\n"
                       "#include <time.h>\n"
                       "double probe(double x){struct timespec t; clock_gettime(CLOCK_MONOTONIC,&t);"
                       " return sqrt(x) + (double)strlen(\"x\") + (double)t.tv_sec;}\n",
                       ["-lm"]),
    "simavr board": (["cc", "-std=c11", "-D_GNU_SOURCE", "-isystem", "/usr/include/simavr",
                      "-isystem", "/usr/include/simavr/parts"],
                     "#include <sim_avr.h>\n#include <sim_elf.h>\n#include <avr_twi.h>\n"
                     "#include <avr_uart.h>\n#include <libelf.h>\n"
                     "int main(void){return avr_make_mcu_by_name(\"atmega328p\") != 0;}\n",
                     ["-lsimavr", "-lelf", "-lm"]),
}


def listed_packages() -> list[str]:
    text = (ROOT / "tools" / "ensure-deps.sh").read_text()
    m = re.search(r"DEB_PACKAGES=\(([^)]*)\)", text)
    if not m:
        raise SystemExit("check-deps: no DEB_PACKAGES=(...) in tools/ensure-deps.sh")
    return m.group(1).split()


def closure(packages: list[str]) -> set[str]:
    out = subprocess.run(
        ["apt-cache", "depends", "--recurse", "--no-recommends", "--no-suggests",
         "--no-conflicts", "--no-breaks", "--no-replaces", "--no-enhances", *packages],
        capture_output=True, text=True, check=True).stdout
    return {line.strip("<> ") for line in out.splitlines() if line and not line[0].isspace()}


def _paths_in(text: str) -> set[Path]:
    found = set()
    for token in re.split(r"[\s()'\"=,:]+", text):
        token = token.lstrip(".")           # -H prints headers behind dots
        if token.startswith("/") and not token.startswith(("/tmp", "/proc", "/dev")):
            p = Path(token)
            if p.is_file():
                found.add(p)
    return found


def base_system() -> set[str]:
    """Packages every Debian system has: Essential, or of required priority."""
    out = subprocess.run(["dpkg-query", "-W", "-f", "${Package} ${Essential} ${Priority}\n"],
                         capture_output=True, text=True, check=True).stdout
    return {f[0] for f in (line.split() for line in out.splitlines())
            if len(f) > 1 and ("yes" in f[1:] or "required" in f[1:])}


def probe_files(name: str, flags: list[str], source: str, libs: list[str]) -> set[Path]:
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text(source)
        cmd = [*flags, "-v", "-H", "-o", str(Path(tmp) / "probe"), str(src), *libs,
               "-Wl,--trace"]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            raise SystemExit(f"check-deps: the {name} probe does not build:\n"
                             f"{' '.join(cmd)}\n{run.stderr[-2000:]}")
        return _paths_in(run.stdout + "\n" + run.stderr)


def touched_files() -> dict[Path, str]:
    files: dict[Path, str] = {}
    for name, (flags, source, libs) in PROBES.items():
        for p in probe_files(name, flags, source, libs):
            files.setdefault(p, name)
    for prog in PROGRAMS:
        where = shutil.which(prog)
        if where is None:
            raise SystemExit(f"check-deps: {prog} is not installed")
        files.setdefault(Path(where), "program")
    files.setdefault(BOOTLOADER, "flashing test")
    return files


def owner(path: Path) -> str | None:
    for candidate in dict.fromkeys((path, Path(os.path.realpath(path)))):
        run = subprocess.run(["dpkg-query", "-S", str(candidate)], capture_output=True,
                             text=True)
        if run.returncode == 0:
            # "pkg[:arch][, pkg2]: /path"; a diversion line starts with "diversion".
            for line in run.stdout.splitlines():
                if not line.startswith("diversion"):
                    return line.split(":")[0].split(",")[0].strip()
    return None


def missing_owners() -> dict[str, list[str]]:
    """Owner package -> example files, for owners outside the closure."""
    have = closure(listed_packages()) | base_system()
    missing: dict[str, list[str]] = {}
    for path, why in sorted(touched_files().items()):
        pkg = owner(path)
        if pkg is None or pkg.split(":")[0] in have:
            continue                     # not a package's file (pyenv, .venv), or covered
        missing.setdefault(pkg, []).append(f"{path} ({why})")
    return missing


def main() -> int:
    missing = missing_owners()
    for pkg, files in missing.items():
        print(f"check-deps: {pkg} is used by the build but not in tools/ensure-deps.sh's "
              f"closure: {', '.join(files[:3])}")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
