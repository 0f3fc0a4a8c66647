"""The GUI's pure helpers (ES modules), run in the browser itself."""

from __future__ import annotations

import pytest
from conftest import Page


@pytest.fixture(scope="module")
def page(browser, server):
    page = Page(browser, server, server.token)
    yield page
    page.context.close()


@pytest.fixture
def run(page):
    """Evaluate an async JS function body in the page; the modules are imported from the server."""
    def _run(body: str):
        return page.page.evaluate(f"async () => {{ {body} }}")
    yield _run
    assert page.errors == []


def test_sample_window_keeps_the_newest_samples_in_order_and_blanks_as_null(run):
    out = run("""
        const { SampleWindow } = await import('/js/samples.js');
        const w = new SampleWindow(['t_s', 'x'], 100);
        for (let i = 0; i < 350; i++) w.push({ t_s: i * 0.02, x: i % 7 === 0 ? NaN : i });
        const [t, x] = w.tail(['t_s', 'x'], 1.0);
        return { length: w.length, n: t.length, t0: t[0], tLast: t[t.length - 1], x, last: w.last('x') };
    """)
    assert out["length"] == 100
    assert out["n"] == 51   # 1 s at 50 Hz, both ends included
    assert out["tLast"] == pytest.approx(349 * 0.02)
    assert out["t0"] == pytest.approx(299 * 0.02)
    assert out["x"][0] == 299 and out["x"][-1] == 349
    assert out["x"][301 - 299] is None   # 301 = 7 * 43 was NaN
    assert out["last"] == 349


def test_joystick_dead_zone_rates_and_yaw_wrap(run):
    out = run("""
        const j = await import('/js/joystick.js');
        const cfg = { yawRate: 15, maxSpeed: 1.5, heightRate: 0.5 };
        return {
          dz: [j.applyDeadzone(0.05, 0.08), j.applyDeadzone(1, 0.08), j.applyDeadzone(-0.54, 0.08)],
          wrap: [j.wrapDeg(190), j.wrapDeg(-180), j.wrapDeg(540), j.wrapDeg(-181)],
          step: j.stepSetpoints({ yaw_deg: 179, u_mps: 0, height_m: 0.05 }, { yaw: 1, speed: -0.5, height: -1 }, cfg, 0.2),
        };
    """)
    assert out["dz"][0] == 0 and out["dz"][1] == 1
    assert out["dz"][2] == pytest.approx(-0.5)
    assert out["wrap"] == [-170, 180, 180, 179]
    assert out["step"]["yaw_deg"] == pytest.approx(-178)
    assert out["step"]["u_mps"] == pytest.approx(-0.75)
    assert out["step"]["height_m"] == 0   # never below the ground


def test_server_errors_name_the_field(run):
    out = run("""
        const { describeError } = await import('/js/api.js');
        return [
          describeError(422, { detail: [{ loc: ['body', 'height_m'], msg: 'Input should be less than or equal to 500' }] }),
          describeError(422, { detail: 'height.P: 99 is out of range [0, 20] N/m' }),
          describeError(404, { detail: 'no active session' }),
        ];
    """)
    assert out[0]["message"] == "height_m: Input should be less than or equal to 500"
    assert out[0]["fields"] == [{"path": "height_m", "msg": "Input should be less than or equal to 500"}]
    assert out[1]["fields"] == [{"path": "height.P", "msg": "99 is out of range [0, 20] N/m"}]
    assert out[2] == {"message": "no active session", "fields": []}


def test_plan_grid_steps_and_plot_ranges(run):
    out = run("""
        const { gridStep } = await import('/js/planview.js');
        const { paddedRange } = await import('/js/plots.js');
        return { steps: [gridStep(8), gridStep(1), gridStep(40), gridStep(0.3)],
                 flat: paddedRange(1)(null, 4, 4), wide: paddedRange(1)(null, 0, 10), empty: paddedRange(2)(null, null, null) };
    """)
    assert out["steps"] == [10, 100, 2, 500]
    assert out["flat"] == pytest.approx([3.5, 4.5])
    assert out["wide"] == pytest.approx([-0.5, 10.5])
    assert out["empty"] == [-1, 1]


def test_csv_parsing_of_a_flight_log(run):
    out = run("""
        const { parseCsv } = await import('/js/csv.js');
        return parseCsv('t_s,mode,height_m,wp_index\\r\\n0,idle,0.5,\\r\\n0.02,closed_loop,0.51,1\\r\\n');
    """)
    assert out["header"] == ["t_s", "mode", "height_m", "wp_index"]
    assert out["columns"]["mode"] == ["idle", "closed_loop"]
    assert out["columns"]["height_m"] == [0.5, 0.51]
    assert out["columns"]["wp_index"] == [None, 1]


def test_server_warnings_show_while_active_and_clear(run):
    out = run("""
        const w = await import('/js/warnings.js');
        const texts = () => w.currentWarnings().map((i) => i.text);
        const ev = (kind, data) => w.takeEvent({ type: 'event', kind, data });
        ev('warning', { code: 'thrust_saturation', active: true, message: 'thrust saturation: thruster 1 at 10 N' });
        ev('command_failed', { level: 'warning', message: 'PARAM_SET LLC_ROLL_P not confirmed' });
        const during = texts();
        ev('warning', { code: 'thrust_saturation', active: false, message: 'cleared: thrust saturation' });
        w.setClientWarning('test', 'a panel says so', true);
        const after = texts();
        const later = w.currentWarnings(performance.now() + 11000).map((i) => i.text);
        w.setClientWarning('test', null);
        return { during, after, later };
    """)
    assert "thrust saturation: thruster 1 at 10 N" in out["during"]
    assert "command failed: PARAM_SET LLC_ROLL_P not confirmed" in out["during"]
    assert "thrust saturation: thruster 1 at 10 N" not in out["after"]
    assert "a panel says so" in out["after"]
    assert "command failed: PARAM_SET LLC_ROLL_P not confirmed" not in out["later"]
