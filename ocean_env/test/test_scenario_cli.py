"""The scenario command line: exit codes, output, and that it writes nothing."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest
import yaml

from ocean_env.scenario import default_scenario_path, load_scenario, scenario_from_mapping
from ocean_env.scenario_cli import main


def listing(path: pathlib.Path) -> list[tuple[str, int, int]]:
    return sorted((str(p.relative_to(path)), p.stat().st_size, p.stat().st_mtime_ns) for p in path.rglob('*'))


def run_module(args, cwd):
    return subprocess.run([sys.executable, '-m', 'ocean_env.scenario_cli', *args], cwd=cwd, capture_output=True,
                          text=True, timeout=60, env=dict(os.environ))


def test_validate_good_and_bad_files_as_a_module(tmp_path):
    good = tmp_path / 'good.yaml'
    good.write_text(default_scenario_path().read_text(encoding='utf-8'), encoding='utf-8')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: x\nseed: 1\nformation: {glider_count: 0}\n', encoding='utf-8')
    before = listing(tmp_path)
    ok = run_module(['validate', str(good)], tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert "Scenario 'paper_section5'" in ok.stdout and 'within the sea_trial band' in ok.stdout
    assert ok.stdout.count('\n') == 1
    failed = run_module(['validate', str(bad)], tmp_path)
    assert failed.returncode == 2
    assert failed.stdout == ''
    assert failed.stderr.startswith('scenario error: ')
    assert 'formation.glider_count: out of range (value: 0); allowed: an integer >= 1 and <= 100' in failed.stderr
    assert listing(tmp_path) == before


@pytest.mark.parametrize('text', ['', 'a: [', 'name: x\nseed: 1\nmission: {dt_s: .nan}\n'])
def test_bad_files_exit_2_and_write_nothing(tmp_path, capsys, text):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text, encoding='utf-8')
    before = listing(tmp_path)
    for command in ('validate', 'show'):
        assert main([command, str(bad)]) == 2
        captured = capsys.readouterr()
        assert captured.out == '' and captured.err.startswith('scenario error: ')
    assert main(['validate', str(tmp_path / 'missing.yaml')]) == 2
    assert 'file not found' in capsys.readouterr().err
    assert listing(tmp_path) == before


def test_show_prints_the_resolved_scenario(capsys):
    assert main(['show', str(default_scenario_path('weak'))]) == 0
    text = capsys.readouterr().out
    shown = yaml.safe_load(text)
    assert shown['controller']['rui']['dwell_s'] == 30.0
    assert scenario_from_mapping(shown) == load_scenario(default_scenario_path('weak'))


def test_default_path(capsys):
    assert main(['default-path']) == 0
    assert pathlib.Path(capsys.readouterr().out.strip()) == default_scenario_path()
    assert main(['default-path', 'strong']) == 0
    assert capsys.readouterr().out.strip().endswith('strong.yaml')
    assert main(['default-path', 'nope']) == 2


@pytest.mark.parametrize('argv', [[], ['frobnicate'], ['validate'], ['show'], ['validate', 'a', 'b'],
                                  ['default-path', 'a', 'b']])
def test_usage_errors_exit_2(capsys, argv):
    assert main(argv) == 2
    assert 'usage:' in capsys.readouterr().err


def test_help_exits_0(capsys):
    assert main(['--help']) == 0
    assert 'usage:' in capsys.readouterr().out
