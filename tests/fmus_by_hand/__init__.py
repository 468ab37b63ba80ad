"""Tiny hand-written C FMUs, shaped like other tools' output, built by the tests with gcc.

Each model (``modes.c``, ``alias.c``, ``counter.c``) is one C file over ``instance.h``; ``fmi2.c``
and ``fmi3.c`` wrap it as an FMI 2.0 or 3.0 co-simulation FMU with the headers fmpy ships. The
model description is one of the XML files here, optionally edited by the test. fmpy binds every
FMI function of its slave classes, so the ones a model does not need are stubs that fail.
"""

from __future__ import annotations

import inspect
import re
import subprocess
import zipfile
from collections.abc import Callable
from pathlib import Path

import fmpy
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

HERE = Path(__file__).resolve().parent
HEADERS = Path(fmpy.__file__).parent / "c-code"


def build_fmu(folder: Path, description: str, edit: Callable[[str], str] | None = None,
              name: str | None = None) -> Path:
    """Compile the FMU of ``description`` (e.g. ``"modes2.xml"``) into ``folder``; ``edit`` changes its XML."""
    xml = (HERE / description).read_text()
    xml = edit(xml) if edit else xml
    fmi = 3 if 'fmiVersion="3.0"' in xml else 2
    identifier = re.search(r'modelIdentifier="(\w+)"', xml).group(1)
    folder.mkdir(parents=True, exist_ok=True)
    stubs = folder / f"{identifier}_stubs{fmi}.c"
    stubs.write_text(_stubs(fmi))
    library = folder / f"{identifier}{fmi}.so"
    compiled = subprocess.run(["gcc", "-shared", "-fPIC", "-std=c99", "-Wall", "-Wno-unused-function",
                               f"-DFMI{fmi}_FUNCTION_PREFIX=", f'-DMODEL="{identifier}.c"', f"-I{HERE}",
                               f"-I{HEADERS}", str(HERE / f"fmi{fmi}.c"), str(stubs), "-o", str(library), "-lm"],
                              capture_output=True, text=True)
    if compiled.returncode:
        raise RuntimeError(f"gcc could not build {description}:\n{compiled.stderr}")
    path = folder / f"{name or Path(description).stem}.fmu"
    platform = "x86_64-linux" if fmi == 3 else "linux64"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("modelDescription.xml", xml)
        archive.write(library, f"binaries/{platform}/{identifier}.so")
    return path


def _stubs(fmi: int) -> str:
    """C definitions, returning fmiError, of the functions fmpy binds that ``fmi<N>.c`` does not define."""
    slave = FMU3Slave if fmi == 3 else FMU2Slave
    defined = set(re.findall(rf"\b(fmi{fmi}\w+)\(", (HERE / f"fmi{fmi}.c").read_text()))
    defined |= {f"fmi{fmi}{verb}{kind}" for verb in ("Get", "Set") for kind in re.findall(
        r"^NUMBERS\((\w+),", (HERE / f"fmi{fmi}.c").read_text(), re.MULTILINE)}
    wanted = [name for name, _ in inspect.getmembers(slave) if name.startswith(f"fmi{fmi}")]
    return "".join(f"int {name}(void) {{ return 3; }}\n" for name in wanted if name not in defined)
