"""The `mimiclab` command against hostile input: a token's name cannot drive the
terminal of whoever lists the tokens, and a job file's aliases cannot expand it without bound."""

from backend.auth import create_token
from backend.cli import MAX_YAML_VALUES, load_job_file, main
from backend.testing import free_port

BOMB = """kind: synthetic
config:
  a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]
  b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
  c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
  d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
  e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
  f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
  g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
  h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]
"""


def test_token_list_escapes_control_characters_in_names(service, monkeypatch, capsys):
    monkeypatch.delenv("DATABASE_URL", raising=False)
    monkeypatch.setenv("MIMICLAB_HOME", str(service.settings.home))
    if service.settings.database_url:
        monkeypatch.setenv("DATABASE_URL", service.settings.database_url)
    create_token(service.db, "ev\x1b[2Jil\u202e\r")
    assert main(["token", "list"]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\u202e" not in out and "\r" not in out
    assert "ev\\x1b[2Jil\\u202e\\r" in out


def test_submit_refuses_a_yaml_alias_bomb_before_sending(tmp_path, capsys):
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(BOMB)
    url = f"http://127.0.0.1:{free_port()}"  # nothing listens: the file never gets that far
    assert main(["submit", str(bomb), "--url", url, "--token", "mlt_x"]) == 2
    err = capsys.readouterr().err
    assert f"its aliases expand it past {MAX_YAML_VALUES} values" in err


def test_a_job_file_may_still_use_aliases_within_bounds(tmp_path):
    path = tmp_path / "job.yaml"
    path.write_text("kind: synthetic\nbase: &b {steps: 3}\nconfig: {<<: *b, work: 2}\n")
    assert load_job_file(path)["config"] == {"steps": 3, "work": 2}
    path.write_text("kind: synthetic\nconfig: &c [*c]\n")  # a document inside itself
    try:
        load_job_file(path)
    except ValueError as e:
        assert "or into itself" in str(e)
    else:
        raise AssertionError("a recursive alias was loaded")
