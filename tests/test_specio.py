"""Tests of robctl.yamlio and robctl.specio: safe YAML with line marks, error rendering, overrides."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Annotated, Literal

import pytest
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from robctl.errors import SpecError
from robctl.specio import MAX_ERRORS, apply_overrides, did_you_mean, field_names_at, validation_error_to_spec_error
from robctl.yamlio import OVERRIDDEN, dump_yaml, format_path, line_for, load_yaml, load_yaml_text


def load(text: str) -> tuple[object, dict]:
    """`load_yaml_text` on dedented text, as ``spec.yaml``."""
    return load_yaml_text(textwrap.dedent(text), "spec.yaml")


def spec_error(text: str) -> SpecError:
    """The `SpecError` loading `text` raises."""
    with pytest.raises(SpecError) as info:
        load(text)
    return info.value


# --------------------------------------------------------------------------
# a small schema: discriminated union on `kind`, nested list, dict, optional


def _positive(v: float) -> float:
    if v <= 0:
        raise ValueError("must be positive")
    return v


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PD(_Strict):
    kind: Literal["pd"]
    kp: list[Annotated[float, AfterValidator(_positive)]]
    kd: float = 1.0

    @model_validator(mode="after")
    def _kd_small(self) -> PD:
        if self.kd > 100:
            raise ValueError("kd above 100")
        return self


class CT(_Strict):
    kind: Literal["computed_torque"]
    wn: float


class Link(_Strict):
    name: str
    mass: tuple[float, float]


class Spec(_Strict):
    name: str
    seed: int = 0
    controller: Annotated[PD | CT, Field(discriminator="kind")]
    links: list[Link] = []
    extra: Link | None = None
    by_name: dict[str, Link] = {}
    either: int | list[int] = 0


def rendered(text: str, **kwargs: object) -> list[str]:
    """Rendered error lines of validating `text` against `Spec`."""
    data, marks = load(text)
    with pytest.raises(ValidationError) as info:
        Spec.model_validate(data)
    kwargs.setdefault("model", Spec)
    return validation_error_to_spec_error(info.value, marks, "spec.yaml", **kwargs).errors


BAD_SPEC = """\
    name: demo
    controller:
      kind: pd
      kp: [100, -1]
      kp_gain: 3
    links:
      - name: upper
        mass: [1.0, heavy]
      - mass: [1, 2]
    extra:
      nam: lower
    by_name:
      tool:
        name: 7
        mass: [0, 1]
    either: z
    """


# --------------------------------------------------------------------------
# loading and marks


def test_marks_of_nested_keys_and_list_items() -> None:
    data, marks = load("""\
        name: demo
        controller:
          kind: pd
          kp:
            - 100
            - 50
        links:
          - name: a
            mass: [1, 2]
          -
            name: b
        """)
    assert data["controller"]["kp"] == [100, 50]
    assert marks[()] == 1
    assert marks[("name",)] == 1
    assert marks[("controller",)] == 2
    assert marks[("controller", "kind")] == 3
    assert marks[("controller", "kp")] == 4
    assert marks[("controller", "kp", 0)] == 5
    assert marks[("controller", "kp", 1)] == 6
    assert marks[("links", 0)] == 8
    assert marks[("links", 0, "mass")] == 9
    assert marks[("links", 0, "mass", 1)] == 9
    assert marks[("links", 1)] == 11  # the item's node starts at its first key
    assert marks[("links", 1, "name")] == 11


def test_plain_types_and_exponent_floats() -> None:
    data, _ = load("""\
        a: 1
        b: 1.5
        dt: 1e-3
        big: 2.0E6
        s: hello
        t: true
        n: null
        q: '1e-3'
        """)
    assert data == {"a": 1, "b": 1.5, "dt": 0.001, "big": 2.0e6, "s": "hello", "t": True, "n": None, "q": "1e-3"}
    assert type(data["dt"]) is float


def test_unicode_keys_and_values(tmp_path: Path) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text("\ufeffname: ümlaut ✓\nθ_1: [1, 2]\n", encoding="utf-8")
    data, marks = load_yaml(path)
    assert data == {"name": "ümlaut ✓", "θ_1": [1, 2]}
    assert marks[("θ_1",)] == 2
    assert "ümlaut ✓" in dump_yaml(data)


def test_merge_keys_and_anchors() -> None:
    data, marks = load("""\
        base: &base {x: 1, y: 2}
        derived:
          <<: *base
          y: 3
        """)
    assert data["derived"] == {"x": 1, "y": 3}
    assert marks[("derived", "y")] == 4
    assert marks[("derived", "x")] == 1  # where the merged key is written


def test_duplicate_key_is_an_error() -> None:
    err = spec_error("""\
        controller:
          kp: 1
          kd: 2
          kp: 3
        """)
    assert err.errors == ["spec.yaml:4: controller.kp: duplicate key 'kp' (first on line 2)"]
    assert (err.path, err.line, err.file) == ("controller.kp", 4, "spec.yaml")


def test_duplicate_top_level_key() -> None:
    assert spec_error("a: 1\nb: 2\na: 3\n").errors == ["spec.yaml:3: a: duplicate key 'a' (first on line 1)"]


def test_syntax_error_names_the_line() -> None:
    err = spec_error("""\
        name: demo
        seed 3
        controller: {}
        """)
    assert err.line == 2
    assert err.errors == ["spec.yaml:2: invalid YAML: could not find expected ':'"]
    assert "Traceback" not in str(err) and "^" not in str(err)


def test_unclosed_flow_list() -> None:
    err = spec_error("kp: [1, 2\nkd: 3\n")
    assert err.line == 2
    assert err.errors[0].startswith("spec.yaml:2: invalid YAML: expected ',' or ']'")
    assert "on line 1" in err.errors[0]


def test_tab_indentation() -> None:
    assert spec_error("a:\n\t- 1\n").errors == ["spec.yaml:2: invalid YAML: tab character (indent with spaces)"]


def test_several_documents_are_refused() -> None:
    assert spec_error("a: 1\n---\nb: 2\n").line == 2


@pytest.mark.parametrize(
    "text",
    [
        "x: !!python/object/apply:os.system [echo hi]\n",
        "x: !!python/object:collections.OrderedDict {}\n",
        "x: !!python/name:os.system\n",
    ],
)
def test_safe_loader_refuses_python_tags(text: str) -> None:
    err = spec_error(text)
    assert err.line == 1
    assert "unsupported YAML tag '!!python/" in err.message


def test_custom_tag_is_refused_with_line() -> None:
    assert spec_error("a: 1\nb: !secret x\n").line == 2


def test_unhashable_key() -> None:
    assert "plain scalar" in spec_error("? [1, 2]\n: 3\n").message


def test_recursive_alias_terminates() -> None:
    data, marks = load("a: &a [1, *a]\n")
    assert data["a"][1] is data["a"]
    assert marks[("a", 1)] == 1


@pytest.mark.parametrize("text", ["", "\n\n", "# just a comment\n"])
def test_empty_file(text: str) -> None:
    assert "empty" in spec_error(text).message


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(SpecError) as info:
        load_yaml(tmp_path / "nope.yaml")
    assert info.value.message == "file not found"
    assert info.value.errors == [f"{tmp_path / 'nope.yaml'}: file not found"]


def test_directory_and_binary_file(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="directory"):
        load_yaml(tmp_path)
    binary = tmp_path / "x.yaml"
    binary.write_bytes(b"a: \xff\xfe\n")
    with pytest.raises(SpecError, match="UTF-8"):
        load_yaml(binary)


def test_control_character() -> None:
    err = spec_error("a: 1\nb: \x07\n")
    assert err.line == 2 and "unacceptable character" in err.message


# --------------------------------------------------------------------------
# locations


def test_format_path() -> None:
    assert format_path(("controller", "kp", 1)) == "controller.kp[1]"
    assert format_path(("links", 0, "mass", 1)) == "links[0].mass[1]"
    assert format_path((0, "a")) == "[0].a"
    assert format_path(()) == ""


def test_line_for_skips_union_tags_and_labels() -> None:
    _, marks = load("""\
        controller:
          kind: pd
          kp: [1, 2]
        either:
          - 3
        """)
    assert line_for(marks, ("controller", "pd", "kp")) == 3
    assert line_for(marks, ("controller", "pd", "kp", 1)) == 3
    assert line_for(marks, ("controller", "function-after[f(), PD]", "kp")) == 3
    assert line_for(marks, ("either", "list[int]", 0)) == 5
    assert line_for(marks, ("controller", "pd", "absent")) == 1
    assert line_for(marks, ("controller", "pd")) == 1
    assert line_for(marks, ("nothing", "here")) == 1  # the root
    assert line_for(marks, ()) == 1
    assert line_for({}, ("a",)) is None


def test_line_for_unhashable_loc_element() -> None:
    _, marks = load("a: 1\n")
    assert line_for(marks, ("a", ["weird"])) == 1


def test_field_names_at_follows_models_unions_lists_dicts() -> None:
    assert field_names_at(Spec, ()) == ["name", "seed", "controller", "links", "extra", "by_name", "either"]
    assert field_names_at(Spec, ("controller", "pd")) == ["kind", "kp", "kd"]
    assert field_names_at(Spec, ("controller", "computed_torque")) == ["kind", "wn"]
    assert field_names_at(Spec, ("controller", "PD")) == ["kind", "kp", "kd"]
    assert field_names_at(Spec, ("controller",)) == ["kind", "kp", "kd", "wn"]
    assert field_names_at(Spec, ("links", 3)) == ["name", "mass"]
    assert field_names_at(Spec, ("extra",)) == ["name", "mass"]
    assert field_names_at(Spec, ("by_name", "tool")) == ["name", "mass"]
    assert field_names_at(Spec, ("links",)) is None
    assert field_names_at(Spec, ("links", 0, "mass", 1)) is None
    assert field_names_at(Spec, ("seed",)) is None


def test_field_names_at_uses_aliases_and_tags() -> None:
    from pydantic import Discriminator, Tag

    class A(_Strict):
        gain_value: float = Field(1.0, alias="gain")

    class B(_Strict):
        other: int = 0

    def pick(v: object) -> str:
        return "a" if isinstance(v, dict) and "gain" in v else "b"

    class Top(_Strict):
        part: Annotated[Annotated[A, Tag("a")] | Annotated[B, Tag("b")], Discriminator(pick)]
        parts: list[tuple[A, B]] | None = None

    assert field_names_at(Top, ("part", "a")) == ["gain"]
    assert field_names_at(Top, ("part", "b")) == ["other"]
    assert field_names_at(Top, ("parts", 0, 1)) == ["other"]


def test_did_you_mean() -> None:
    assert did_you_mean("kp_gain", ["kind", "kp", "kd"]) == " (did you mean 'kp'?)"
    assert did_you_mean("Kp", ["kp", "kd"]) == " (did you mean 'kp'?)"
    assert did_you_mean("contrller", ["controller", "seed"]) == " (did you mean 'controller'?)"
    assert did_you_mean("zzz", ["a", "b"]) == " (expected one of: a, b)"
    assert did_you_mean("zzz", []) == ""
    assert did_you_mean("z", [str(i) for i in range(10)]).endswith(", ...)")


# --------------------------------------------------------------------------
# rendering validation errors


def test_rendered_lines_with_tags_lists_and_did_you_mean() -> None:
    assert rendered(BAD_SPEC) == [
        "spec.yaml:4: controller.kp[1]: must be positive (got -1)",
        "spec.yaml:5: controller.kp_gain: unknown key 'kp_gain' (did you mean 'kp'?)",
        "spec.yaml:8: links[0].mass[1]: Input should be a valid number, unable to "
        "parse string as a number (got 'heavy')",
        "spec.yaml:9: links[1].name: required key missing",
        "spec.yaml:10: extra.name: required key missing",
        "spec.yaml:10: extra.mass: required key missing",
        "spec.yaml:11: extra.nam: unknown key 'nam' (did you mean 'name'?)",
        "spec.yaml:14: by_name.tool.name: Input should be a valid string (got 7)",
        "spec.yaml:16: either: Input should be a valid integer, unable to parse "
        "string as an integer; or Input should be a valid list (got 'z')",
    ]


def test_rendering_without_model_still_maps_paths() -> None:
    lines = rendered(BAD_SPEC, model=None)
    assert lines[1] == "spec.yaml:5: controller.kp_gain: unknown key 'kp_gain'"
    assert lines[3] == "spec.yaml:9: links[1].name: required key missing"


def test_allowed_keys_hook() -> None:
    def hook(loc: tuple) -> list[str] | None:
        return ["kp", "kd", "kind"] if loc == ("controller", "pd") else None

    lines = rendered(BAD_SPEC, model=None, allowed_keys=hook)
    assert lines[1].endswith("unknown key 'kp_gain' (did you mean 'kp'?)")


def test_model_validator_inside_tagged_union_drops_the_tag() -> None:
    assert rendered("""\
        name: x
        controller:
          kind: pd
          kp: [1]
          kd: 1000
        """) == ["spec.yaml:2: controller: kd above 100"]


def test_bad_and_missing_union_tag() -> None:
    assert rendered("name: x\ncontroller:\n  kind: pdd\n") == [
        "spec.yaml:3: controller.kind: unknown kind 'pdd' (did you mean 'pd'?)"
    ]
    assert rendered("name: x\ncontroller:\n  kp: [1]\n") == [
        "spec.yaml:2: controller: required key 'kind' missing (it selects the type)"
    ]


def test_missing_key_in_tagged_member_and_top_level() -> None:
    assert rendered("controller:\n  kind: computed_torque\n") == [
        "spec.yaml:1: name: required key missing",
        "spec.yaml:1: controller.wn: required key missing",
    ]


def test_wrong_container_and_unknown_top_level_key() -> None:
    assert rendered("name: x\ncontroller: 5\nseeed: 2\n") == [
        "spec.yaml:2: controller: expected a mapping (got 5)",
        "spec.yaml:3: seeed: unknown key 'seeed' (did you mean 'seed'?)",
    ]


def test_prefix_is_prepended_to_paths() -> None:
    lines = rendered("name: x\ncontroller: {kind: ct}\n", prefix=("robot", "sidecar"))
    assert lines == [
        "spec.yaml:2: robot.sidecar.controller.kind: unknown kind 'ct' (expected one of: pd, computed_torque)"
    ]


def test_spec_error_fields_and_limit() -> None:
    items = "\n".join(f"  - {{name: {i}, mass: [1, 2]}}" for i in range(20))
    data, marks = load(f"name: x\ncontroller: {{kind: pd, kp: [1]}}\nlinks:\n{items}\n")
    with pytest.raises(ValidationError) as info:
        Spec.model_validate(data)
    err = validation_error_to_spec_error(info.value, marks, "spec.yaml", model=Spec)
    assert len(err.errors) == MAX_ERRORS + 1
    assert err.errors[-1] == f"... and {20 - MAX_ERRORS} more"
    assert err.errors[0] == "spec.yaml:4: links[0].name: Input should be a valid string (got 0)"
    assert (err.path, err.line, err.file) == ("links[0].name", 4, "spec.yaml")
    assert isinstance(err, ValueError)
    assert str(err) == "\n".join(err.errors)


def test_long_messages_are_cut_to_one_line() -> None:
    class M(_Strict):
        mode: Literal[tuple(f"mode_number_{i}" for i in range(40))]  # type: ignore[valid-type]

    data, marks = load("mode: nope\n")
    with pytest.raises(ValidationError) as info:
        M.model_validate(data)
    (line,) = validation_error_to_spec_error(info.value, marks, "f.yaml", model=M).errors
    assert len(line) < 200 and "\n" not in line and line.endswith("…")


# --------------------------------------------------------------------------
# overrides


BASE = {
    "name": "demo",
    "seed": 0,
    "controller": {"kind": "pd", "kp": [1, 2], "gains": {"a": 1, "b": {"c": 2}}},
    "links": [{"name": "l1", "mass": 1.0}, {"name": "l2", "mass": 2.0}],
    "disturbance": None,
}


def test_override_value_types() -> None:
    out = apply_overrides(
        BASE,
        [
            "controller.kp=[100,100]",
            "seed=3",
            "name=foo",
            "controller.kind='pd'",
            "links[0].mass=1e-3",
            "disturbance=",
            "name2=on",
        ],
    )
    assert out["controller"]["kp"] == [100, 100]
    assert out["seed"] == 3 and type(out["seed"]) is int
    assert out["name"] == "foo"
    assert out["links"][0]["mass"] == 0.001
    assert out["disturbance"] is None
    assert out["name2"] is True  # YAML 1.1, as in spec files


def test_override_does_not_mutate_input() -> None:
    before = dump_yaml(BASE)
    out = apply_overrides(BASE, ["controller.gains.b.c=5", "links[1].mass=9"])
    assert dump_yaml(BASE) == before
    assert out["controller"]["gains"]["b"]["c"] == 5
    assert out is not BASE and out["links"] is not BASE["links"]


def test_override_lists_replaced_mappings_merged() -> None:
    out = apply_overrides(BASE, ["controller.kp=[7]", "controller.gains={b: {d: 4}, e: 5}"])
    assert out["controller"]["kp"] == [7]
    assert out["controller"]["gains"] == {"a": 1, "b": {"c": 2, "d": 4}, "e": 5}
    out = apply_overrides(BASE, ["controller.gains=[1]"])
    assert out["controller"]["gains"] == [1]
    out = apply_overrides(BASE, ["controller={kind: computed_torque}"])
    assert out["controller"]["kind"] == "computed_torque"
    assert out["controller"]["kp"] == [1, 2]


def test_override_list_index_both_spellings() -> None:
    out = apply_overrides(BASE, ["links[1].mass=3", "links.0.name=base", "controller.kp[0]=10", "controller.kp.-1=20"])
    assert [link["mass"] for link in out["links"]] == [1.0, 3]
    assert out["links"][0]["name"] == "base"
    assert out["controller"]["kp"] == [10, 20]


def test_override_adds_new_leaf_keys() -> None:
    out = apply_overrides(BASE, ["controller.kd=[3, 3]", "simulation={t_end: 2}", "controller.kpp=1"])
    assert out["controller"]["kd"] == [3, 3]
    assert out["simulation"] == {"t_end": 2}
    assert out["controller"]["kpp"] == 1  # left to schema validation


def test_override_unicode() -> None:
    out = apply_overrides(BASE, ["name=Bahnverfolgung θ ✓", "θ=1"])
    assert out["name"] == "Bahnverfolgung θ ✓" and out["θ"] == 1


@pytest.mark.parametrize(
    ("override", "line"),
    [
        ("controller.kpp.x=1", "--set controller.kpp.x=1: unknown key 'kpp' (did you mean 'kp'?)"),
        ("contrller.kp=1", "--set contrller.kp=1: unknown key 'contrller' (did you mean 'controller'?)"),
        ("seed", "--set seed: expected KEY.PATH=VALUE"),
        ("=3", "--set =3: expected KEY.PATH=VALUE"),
        ("a..b=1", "--set a..b=1: bad key path 'a..b'"),
        (
            "controller.kp.x=1",
            "--set controller.kp.x=1: 'controller.kp' is a list: use an index, like controller.kp[0]",
        ),
        ("links[5].mass=1", "--set links[5].mass=1: index 5 out of range for 'links' (2 items)"),
        ("links[2]=1", "--set links[2]=1: index 2 out of range for 'links' (2 items)"),
        ("seed.x=1", "--set seed.x=1: 'seed' is a number, not a mapping"),
        (
            "disturbance.bound=1",
            "--set disturbance.bound=1: 'disturbance' is null, not a mapping (set it whole: --set disturbance={...})",
        ),
        ("controller[0]=1", "--set controller[0]=1: 'controller' is a mapping, not a list"),
    ],
)
def test_override_errors(override: str, line: str) -> None:
    with pytest.raises(SpecError) as info:
        apply_overrides(BASE, [override])
    assert info.value.errors == [line]


def test_override_bad_values() -> None:
    with pytest.raises(SpecError, match=r"^--set controller.kp=\[1: bad value: invalid YAML"):
        apply_overrides(BASE, ["controller.kp=[1"])
    with pytest.raises(SpecError, match="unsupported YAML tag '!!python/object/apply"):
        apply_overrides(BASE, ["name=!!python/object/apply:os.system [ls]"])


def test_override_updates_marks() -> None:
    data, marks = load("""\
        controller:
          kp: [1, 2]
          kd: 3
        seed: 1
        """)
    out = apply_overrides(data, ["controller.kp=[5, 5, 5]", "controller.new=1"], marks)
    assert out["controller"]["kp"] == [5, 5, 5]
    assert marks[("controller", "kp")] == OVERRIDDEN
    assert marks[("controller", "new")] == OVERRIDDEN
    assert ("controller", "kp", 0) not in marks
    assert marks[("controller", "kd")] == 3
    assert line_for(marks, ("controller", "kp", 2)) is None  # came from --set
    assert line_for(marks, ("controller", "kd")) == 3


def test_errors_in_overridden_values_say_so() -> None:
    data, marks = load("name: x\ncontroller:\n  kind: pd\n  kp: [1]\n")
    data = apply_overrides(data, ["seed=oops", "controller.kpp=2", "controller={kd: 5}"], marks)
    with pytest.raises(ValidationError) as info:
        Spec.model_validate(data)
    err = validation_error_to_spec_error(info.value, marks, "spec.yaml", model=Spec)
    assert err.errors == [
        "spec.yaml: seed: Input should be a valid integer, unable to parse string "
        "as an integer (got 'oops') (from --set)",
        "spec.yaml: controller.kpp: unknown key 'kpp' (did you mean 'kp'?) (from --set)",
    ]


def test_override_of_non_mapping_spec() -> None:
    with pytest.raises(SpecError, match="mapping"):
        apply_overrides([1, 2], ["a=1"])  # type: ignore[arg-type]


# --------------------------------------------------------------------------
# dumping


def test_dump_is_deterministic_and_round_trips() -> None:
    data = {
        "name": "demo",
        "b": 1,
        "a": {"kp": [1.5, 2.0], "text": "1e-3", "tiny": 1e-10, "t": (1, 2)},
        "none": None,
        "flag": False,
        "items": [{"x": 1}, {"y": [1, 2]}],
    }
    text = dump_yaml(data)
    assert text == dump_yaml(data)
    assert text.splitlines()[:2] == ["name: demo", "b: 1"]  # key order kept
    assert "kp: [1.5, 2.0]" in text
    loaded, _ = load_yaml_text(text, "dump")
    assert loaded == {**data, "a": {**data["a"], "t": [1, 2]}}
    assert loaded["a"]["text"] == "1e-3"  # quoted: stays a string


# --------------------------------------------------------------------------
# bounds: aliases and nesting (robctl.yamlio)


def test_alias_marks_are_not_expanded() -> None:
    data, marks = load("""\
        base: &b {x: 1, y: [2, 3]}
        one: *b
        two: *b
        """)
    assert data["one"] is data["two"] is data["base"]
    assert marks[("base", "y", 1)] == 1
    assert marks[("one",)] == 2 and ("one", "x") not in marks  # the alias's own line only


def test_alias_bomb_is_refused_while_composing() -> None:
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    levels += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 7)]
    err = spec_error("\n".join(levels) + "\n")
    assert "more than 200000 nodes with aliases expanded" in err.message and err.line == 6


def test_nesting_is_bounded_as_written_and_expanded() -> None:
    from robctl.yamlio import MAX_DEPTH

    load("a: " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1) + "\n")  # just inside
    assert "nested deeper" in spec_error("a: " + "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1) + "\n").message
    chain = "c0: &c0 [1]\n" + "".join(f"c{i}: &c{i} [*c{i - 1}]\n" for i in range(1, MAX_DEPTH + 2))
    assert "aliases expanded" in spec_error(chain).message


def test_special_files_are_refused_before_reading(tmp_path: Path) -> None:
    import os

    os.mkfifo(tmp_path / "fifo.yaml")
    with pytest.raises(SpecError, match="FIFO"):
        load_yaml(tmp_path / "fifo.yaml")  # would block forever if opened
    with pytest.raises(SpecError, match="character device"):
        load_yaml(Path("/dev/zero"))
    big = tmp_path / "big.yaml"
    with open(big, "wb") as stream:
        stream.truncate(5 * 2**20)
    with pytest.raises(SpecError, match="larger than"):
        load_yaml(big)
