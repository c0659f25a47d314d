"""docs/model.md carries the parameter and port tables generated from the declarations, and they are current."""
from ehsm_physics import doc
from ehsm_physics.catalog import SUBSYSTEMS, subsystem_class


def test_model_doc_tables_are_current():
    assert doc.DOC.read_text() == doc.updated(doc.DOC.read_text()), "run: python -m ehsm_physics.doc"


def test_every_parameter_is_documented_with_unit_and_provenance():
    for name in SUBSYSTEMS:
        for p in subsystem_class(name).parameters:
            assert p.description and p.unit and p.provenance, f"{name}.{p.name}"
        text = doc.DOC.read_text()
        assert f"### {name} " in text
