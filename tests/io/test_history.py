"""Kept versions of saved projects: pruning, listing, restoring, crashes, races, speed."""

from __future__ import annotations

import dataclasses
import errno
import json
import logging
import os
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from envpaint.errors import ProjectError
from envpaint.io import atomic, history
from envpaint.io.history import history_folder
from envpaint.project import (
    STROKE_TEXTS,
    CompositeSpec,
    History,
    Project,
    StrokeSpec,
    StrokeTexts,
    dump_project,
    list_versions,
    load_project,
    parse_project,
    restore_version,
    save_project,
)
from envpaint.project import dump as project_dump
from envpaint.project import schema as project_schema


def stroke(i: int, points: int = 2, **changes: object) -> StrokeSpec:
    base = StrokeSpec(id=f"s{i}", brush="diffuse", color=(1.0, 0.5, 0.25),
                      points=tuple((0.01 * j, 0.5, 0.1 * i) for j in range(points)),
                      radius=0.05, eye=(0.0, 1.2, 3.2))
    return dataclasses.replace(base, **changes)


def with_strokes(n: int, points: int = 2) -> Project:
    return dataclasses.replace(Project.default(),
                               strokes=tuple(stroke(i, points) for i in range(n)))


def test_without_keep_versions_no_history_is_written(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    save_project(path, with_strokes(1))
    save_project(path, with_strokes(2))
    assert not (tmp_path / history.FOLDER).exists()
    assert list_versions(path) == History((), ())


def test_each_save_keeps_the_previous_content_pruned_to_n(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    texts = []
    for n in range(8):
        save_project(path, with_strokes(n), keep_versions=3)
        texts.append(path.read_bytes())
    listing = list_versions(path)
    assert listing.notes == ()
    assert [v.number for v in listing.versions] == [7, 6, 5]  # newest first
    assert [v.strokes for v in listing.versions] == [6, 5, 4]
    for v, text in zip(listing.versions, [texts[6], texts[5], texts[4]], strict=True):
        assert v.path.read_bytes() == text
        assert v.size == len(text)
        assert v.path.parent == history_folder(path) == tmp_path / ".envpaint-history" / "p.json"
    times = [v.time for v in listing.versions]
    assert times == sorted(times, reverse=True)
    assert abs(times[0].timestamp() - time.time()) < 600


def test_saving_the_same_content_adds_no_version(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    for _ in range(3):
        save_project(path, with_strokes(2), keep_versions=5)
    assert list_versions(path).versions == ()
    save_project(path, with_strokes(3), keep_versions=5)
    assert [v.strokes for v in list_versions(path).versions] == [2]


def test_a_file_written_by_someone_else_is_kept_too(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    path.write_text("{ hand edited, not even JSON")
    save_project(path, with_strokes(1), keep_versions=5)
    listing = list_versions(path)
    assert listing.versions == ()  # kept, but not listed as a project ...
    (note,) = listing.notes
    assert "skipped: not a complete JSON file" in note and "000001.json" in note
    assert (history_folder(path) / note.split(": ")[0].rsplit("/", 1)[1]).read_text() \
        == "{ hand edited, not even JSON"  # ... and its bytes are there


def test_listing_skips_corrupt_partial_and_foreign_files_with_a_note(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    for n in range(3):
        save_project(path, with_strokes(n), keep_versions=10)
    folder = history_folder(path)
    good = {v.number for v in list_versions(path).versions}
    text = dump_project(with_strokes(4))
    bad = {
        "20200101T000000.000000Z-000050.json": text[: len(text) // 2],  # partial
        "20200101T000000.000000Z-000051.json": '{"format": "something-else"}',
        "20200101T000000.000000Z-000052.json": '{"format": "envpaint-project", "strokes": 3}',
        "20200101T000000.000000Z-000053.json": "[" * 100_000,
        "20200101T000000.000000Z-000054.json": b"\xff\xfe\x00garbage",
        ".p.json.abc123.tmp": text[:100],
        "notes.txt": "hello",
    }
    for name, content in bad.items():
        data = content if isinstance(content, bytes) else content.encode()
        (folder / name).write_bytes(data)
    (folder / "20200101T000000.000000Z-000055.json").mkdir()  # not even a file
    listing = list_versions(path)
    assert {v.number for v in listing.versions} == good
    assert len(listing.notes) == len(bad) + 1
    for name in [*bad, "20200101T000000.000000Z-000055.json"]:
        assert sum(str(folder / name) in note for note in listing.notes) == 1
    assert any("unfinished write" in n for n in listing.notes)


def test_restore_saves_the_version_and_keeps_the_current_one(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    for n in range(4):
        save_project(path, with_strokes(n), keep_versions=10)
    current = path.read_bytes()
    oldest = list_versions(path).versions[-1]
    assert oldest.strokes == 0
    restored = restore_version(path, oldest, keep=10)
    assert restored == with_strokes(0) and restored.path == path
    assert load_project(path) == with_strokes(0)
    newest = list_versions(path).versions[0]
    assert newest.path.read_bytes() == current  # the pre-restore project is kept
    restore_version(path, newest.number, keep=10)  # by number too
    assert path.read_bytes() == current


def test_restore_refuses_an_invalid_or_unknown_version(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    save_project(path, with_strokes(1), keep_versions=5)
    save_project(path, with_strokes(2), keep_versions=5)
    (version,) = list_versions(path).versions
    version.path.write_text(version.path.read_text().replace('"radius": 0.05', '"radius": -1'))
    before = path.read_bytes()
    with pytest.raises(ProjectError, match=r"000001\.json: strokes\[0\]\.radius: must be > 0"):
        restore_version(path, version)
    with pytest.raises(ProjectError, match="no kept version number 99"):
        restore_version(path, 99)
    assert path.read_bytes() == before


def test_keep_versions_must_be_a_positive_whole_number(tmp_path: Path) -> None:
    for bad in (0, -3, True, 2.5):
        with pytest.raises(ProjectError, match="versions to keep must be a whole number"):
            save_project(tmp_path / "p.json", Project.default(), keep_versions=bad)  # type: ignore[arg-type]
    assert not (tmp_path / "p.json").exists()


def test_a_broken_history_never_blocks_the_save(tmp_path: Path,
                                                caplog: pytest.LogCaptureFixture) -> None:
    path = tmp_path / "p.json"
    (tmp_path / history.FOLDER).write_text("a file where the folder should be")
    save_project(path, with_strokes(1), keep_versions=5)
    with caplog.at_level(logging.WARNING, logger="envpaint.io.history"):
        save_project(path, with_strokes(2), keep_versions=5)
    assert load_project(path) == with_strokes(2)
    assert "cannot lock the history folder" in caplog.text
    assert "cannot keep the previous version" in caplog.text


def test_without_hard_links_versions_are_copied(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    def no_links(src: object, dst: object) -> None:
        raise OSError(errno.EPERM, "Operation not permitted")

    path = tmp_path / "p.json"
    save_project(path, with_strokes(1))
    first = path.read_bytes()
    monkeypatch.setattr(os, "link", no_links)
    save_project(path, with_strokes(2), keep_versions=5)
    (version,) = list_versions(path).versions
    assert version.path.read_bytes() == first
    assert os.stat(version.path).st_ino != os.stat(path).st_ino
    assert not [n for n in os.listdir(history_folder(path)) if n.endswith(".tmp")]


def test_write_new_never_replaces(tmp_path: Path) -> None:
    target = tmp_path / "v.json"
    assert atomic.write_new(target, b"one")
    assert not atomic.write_new(target, b"two")
    assert target.read_bytes() == b"one"
    assert os.listdir(tmp_path) == ["v.json"]  # no temporary file left


def test_stale_temporary_files_are_pruned(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    save_project(path, with_strokes(1), keep_versions=5)
    folder = history_folder(path)
    old, fresh = folder / ".x.old.tmp", folder / ".x.fresh.tmp"
    old.write_text("{")
    fresh.write_text("{")
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    save_project(path, with_strokes(2), keep_versions=5)
    assert not old.exists() and fresh.exists()


CRASH = textwrap.dedent("""
    import dataclasses, os, sys
    from envpaint.io import atomic
    from envpaint.project import Project, StrokeSpec, save_project

    def crash(src, dst):  # the power goes out after the temp file is written
        assert os.path.getsize(src) > 0
        os._exit(3)

    atomic.os.replace = crash
    s = StrokeSpec("new", "diffuse", (1.0, 1.0, 1.0), ((0.0, 0.5, 0.0),), 0.1, (0.0, 1.0, 3.0))
    save_project(sys.argv[1], dataclasses.replace(Project.default(), strokes=(s,)),
                 keep_versions=5)
""")


def test_a_crash_between_the_temp_write_and_the_rename_leaves_the_old_file(
        tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    save_project(path, with_strokes(1), keep_versions=5)
    save_project(path, with_strokes(2), keep_versions=5)
    before = path.read_bytes()
    run = subprocess.run([sys.executable, "-c", CRASH, str(path)], capture_output=True,
                         timeout=120, check=False)
    assert run.returncode == 3, run.stderr.decode()
    assert path.read_bytes() == before
    assert load_project(path) == with_strokes(2)
    leftovers = [n for n in os.listdir(tmp_path) if n.endswith(".tmp")]
    assert len(leftovers) == 1  # the crash left its temporary file, and nothing else
    # the history is readable; the next save neither duplicates nor loses a version
    assert [v.strokes for v in list_versions(path).versions] == [2, 1]
    save_project(path, with_strokes(3), keep_versions=5)
    assert [v.strokes for v in list_versions(path).versions] == [2, 1]
    assert load_project(path) == with_strokes(3)


def test_two_threads_saving_one_project_leave_one_complete_version(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    a, b = with_strokes(30, points=40), with_strokes(60, points=20)
    texts = {dump_project(a).encode(), dump_project(b).encode()}
    save_project(path, Project.default())
    seen: list[bytes] = []
    errors: list[BaseException] = []
    done = threading.Event()

    def saver(project: Project) -> None:
        try:
            for _ in range(25):
                save_project(path, project, keep_versions=8)
        except BaseException as exc:
            errors.append(exc)

    def reader() -> None:
        while not done.is_set():
            seen.append(path.read_bytes())

    threads = [threading.Thread(target=saver, args=(p,)) for p in (a, b)]
    watcher = threading.Thread(target=reader)
    watcher.start()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    done.set()
    watcher.join()
    assert errors == []
    assert path.read_bytes() in texts
    allowed = texts | {dump_project(Project.default()).encode()}
    assert seen and all(text in allowed for text in seen)  # never a mix or a partial file
    listing = list_versions(path)
    assert listing.notes == () and 1 <= len(listing.versions) <= 8
    assert all(v.path.read_bytes() in allowed for v in listing.versions)
    numbers = [v.number for v in listing.versions]
    assert numbers == sorted(set(numbers), reverse=True)


def test_an_unchanged_stroke_is_validated_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """The autosave path: after the first dump, one new stroke costs one stroke's check."""
    project = with_strokes(50, points=5)
    dump_project(project)
    checked: list[dict[str, object]] = []
    real = project_schema._thin_stroke

    def counting(doc: dict[str, object]) -> object:  # runs once per stroke checked
        checked.append(doc)
        return real(doc)

    monkeypatch.setattr(project_schema, "_thin_stroke", counting)
    one_more = dataclasses.replace(project, strokes=(*project.strokes, stroke(99, 5)))
    text = dump_project(one_more)
    assert len(checked) == 1 and checked[0]["id"] == "s99"
    assert text == project_dump._dump_whole(one_more)


def test_strokes_just_loaded_are_not_checked_again(monkeypatch: pytest.MonkeyPatch) -> None:
    """The first autosave after opening a project does not re-validate its strokes."""
    text = project_dump._dump_whole(with_strokes(40, points=3)).replace(
        '"id": "s', '"id": "loaded-s')  # new ids: none of these strokes is remembered yet
    project = parse_project(text)
    STROKE_TEXTS.remember_valid(project.strokes)  # what a document does when it opens a file
    checked: list[object] = []
    real = project_schema._thin_stroke
    monkeypatch.setattr(project_schema, "_thin_stroke",
                        lambda doc: checked.append(doc) or real(doc))
    assert dump_project(project) == text
    assert checked == []


def test_parsing_remembers_nothing() -> None:
    """parse_project is pure: only the caller puts strokes in a memo."""
    text = project_dump._dump_whole(with_strokes(3)).replace('"id": "s', '"id": "pure-s')
    before = len(STROKE_TEXTS)
    project = parse_project(text)
    assert len(STROKE_TEXTS) == before and not any(s in STROKE_TEXTS for s in project.strokes)
    own = StrokeTexts()
    own.remember_valid(project.strokes)
    assert all(s in own for s in project.strokes) and len(STROKE_TEXTS) == before


def test_stroke_by_stroke_output_is_the_whole_documents() -> None:
    odd = (stroke(0, hidden=True, rotation=(0.1, -0.0, 3.0)), stroke(1, color=(0.0, 2.5, 1e-300)),
           dataclasses.replace(stroke(2, brush="specular"), points=((1e300, -1e-300, 0.0),)))
    composite = dataclasses.replace(with_strokes(2), composite=CompositeSpec(
        "plate.png", tilt=5.0))  # a section after the strokes
    for project in (Project.default(), with_strokes(3), composite, dataclasses.replace(
            Project.default(), strokes=odd)):
        text = dump_project(project)
        assert text == project_dump._dump_whole(project)
        assert json.loads(text)["strokes"] == json.loads(project_dump._dump_whole(project))[
            "strokes"]


def test_a_remembered_stroke_does_not_vouch_for_an_equal_one_of_another_type() -> None:
    good = dataclasses.replace(Project.default(), strokes=(stroke(0, hidden=False),))
    dump_project(good)
    odd = dataclasses.replace(Project.default(), strokes=(stroke(0, hidden=0),))  # == False
    assert odd == good
    with pytest.raises(ProjectError, match=r"strokes\[0\]\.hidden: must be true or false"):
        dump_project(odd)
    with pytest.raises(ProjectError, match=r"strokes\[0\]\.radius: must be a number"):
        dump_project(dataclasses.replace(good, strokes=(stroke(0, radius=True),)))


def test_saving_1000_strokes_with_versions_is_fast(tmp_path: Path) -> None:
    """Autosave speed (timings are noisy on a shared machine: the bound is loose; the
    numbers are printed for the record)."""
    path = tmp_path / "p.json"
    base = with_strokes(1000, points=20)
    save_project(path, base, keep_versions=20)
    times = []
    for k in range(10):
        change = dataclasses.replace(base, strokes=(*base.strokes, stroke(2000 + k, 20)))
        start = time.perf_counter()
        save_project(path, change, keep_versions=20)
        times.append(time.perf_counter() - start)
    times.sort()
    print(f"save_project, 1,000 strokes ({path.stat().st_size:,} bytes), keep_versions=20: "
          f"median {times[5] * 1e3:.1f} ms, best {times[0] * 1e3:.1f} ms")
    assert len(list_versions(path).versions) == 10
    assert times[5] < 1.0  # loose: test_an_unchanged_stroke_is_validated_once guards the speed
