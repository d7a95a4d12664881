"""Which command and route read each mountopt document format.

A loader that meets a document of another format says so in one line
(``models.spec_errors.other_format_error``); the service adds who reads that format, which
only it knows: ``format: this is a mountopt.study/1 document, not a mountopt.system/1 one:
`mountopt study run` and POST /api/studies read it``.
"""

from __future__ import annotations

import re

FORMAT_READERS = {
    "mountopt.system/1": "`mountopt evaluate` and POST /api/evaluate",
    "mountopt.study/1": "`mountopt study run` and POST /api/studies",
    "mountopt.measurement/1": "`mountopt gap` and POST /api/gap",
    "mountopt.ride/1": "`mountopt ride` and POST /api/ride",
}

_OTHER_FORMAT = re.compile(r"this is a (?P<found>\S+) document, not a \S+ one(?!:)")


def name_readers(line: str) -> str:
    """``line`` with the readers of the format it names added, if it is an other-format error."""

    def add(match: re.Match[str]) -> str:
        readers = FORMAT_READERS.get(match["found"])
        return f"{match[0]}: {readers} read it" if readers else match[0]

    return _OTHER_FORMAT.sub(add, line)
