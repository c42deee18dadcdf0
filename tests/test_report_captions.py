"""Report captions are clean reStructuredText: `snakemake --report` renders them with docutils,
and a stray |...| (a substitution reference) or a bad inline markup prints an error there."""

import docutils.core
import docutils.utils
import pytest

from .conftest import REPO

CAPTIONS = sorted((REPO / "workflow/report").glob("*.rst"))


def test_there_are_captions():
    assert len(CAPTIONS) >= 8


@pytest.mark.parametrize("caption", CAPTIONS, ids=lambda p: p.name)
def test_caption_renders_without_docutils_warnings(caption):
    docutils.core.publish_doctree(
        caption.read_text(encoding="utf-8"),
        source_path=str(caption),
        settings_overrides={"report_level": 5, "halt_level": 2},  # a warning raises
    )


def test_the_check_catches_an_undefined_substitution():
    with pytest.raises(docutils.utils.SystemMessage, match="Undefined substitution"):
        docutils.core.publish_doctree(
            "distances |BF| and |BL + BR|",
            settings_overrides={"report_level": 5, "halt_level": 2},
        )
