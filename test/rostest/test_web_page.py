"""The web page in headless Chromium against the running simulated system (test/web_page.test).

Debian's chromium and chromedriver, driven by Selenium: the page connects through the bridge,
shows trajectories (ShowTrajectory with progress), selects a motion with the keyboard, plots it,
smooths it, pours it on the simulated arm and shows the success with the pourer's report;
then it sees a refusal's reason, and reconnects by itself when the bridge restarts.
"""
import json
import os
import re
import subprocess

import pytest
import rospy
from extracted import extracted_lab, trajectory_server
from page_driver import fill, open_page, page_errors, press, text_of, wait_text
from selenium.common.exceptions import TimeoutException
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import WebDriverWait
from std_msgs.msg import String

SCREENSHOT = os.environ.get('WEB_SCREENSHOT', '')


@pytest.fixture(scope='module')
def browser(tmp_path_factory):
    bag, _ = extracted_lab(tmp_path_factory, 6, 1, '1')
    server = trajectory_server(bag)
    rospy.init_node('test_web_page', anonymous=True, disable_signals=True)
    rospy.wait_for_service('/pour', 120)
    driver = open_page()
    yield driver
    errors = page_errors(driver)
    driver.quit()
    server.terminate()
    server.wait(10)
    assert not errors, errors                        # no script errors on the page


def test_the_page_connects_through_the_bridge(browser):
    assert wait_text(browser, 'connection', '^connected$') == 'connected'
    assert 'connected to ws://127.0.0.1:9090' in text_of(browser, 'status')


def test_a_narrow_window_stacks_the_cards_without_sideways_scrolling(browser):
    browser.set_window_size(420, 1000)
    try:
        WebDriverWait(browser, 5, 0.1).until(lambda d: d.execute_script(
            "return document.getElementById('motion-table').getBoundingClientRect().top"
            " > document.getElementById('show-form').getBoundingClientRect().bottom"))
        # nothing sticks out sideways once the resize's layout has settled (measured in the
        # same frame as the stacking, a fresh clone's run once read 455 px in a 420 px window)
        sizes = 'return [document.documentElement.scrollWidth, window.innerWidth]'
        try:
            WebDriverWait(browser, 5, 0.1).until(
                lambda d: d.execute_script(sizes)[0] <= d.execute_script(sizes)[1])
        except TimeoutException:
            width, inner = browser.execute_script(sizes)
            raise AssertionError(f'the page is {width} px wide in a {inner} px window') from None
    finally:
        browser.set_window_size(1400, 1300)


def test_show_trajectories_fills_the_list_with_progress(browser):
    fill(browser, 'show-configs', '1')
    press(browser, 'show-btn')
    status = wait_text(browser, 'status', r'show trajectories: (success|failed)', 60)
    assert re.match(r'show trajectories: success: \d+ motions shown', status), status
    rows = browser.find_elements(By.CSS_SELECTOR, '#motion-table tbody tr')
    shown = int(re.search(r'(\d+) motions', status).group(1))
    assert len(rows) == shown > 5
    assert text_of(browser, 'motion-count') == str(shown)
    assert browser.find_element(By.ID, 'show-progress').text == '100 %'
    configs = {r.find_elements(By.TAG_NAME, 'td')[1].text for r in rows}
    assert configs == {'1'}


def select_first_valid(browser):
    """With the keyboard: focus the first row, arrow down to the first valid one, Enter."""
    rows = browser.find_elements(By.CSS_SELECTOR, '#motion-table tbody tr')
    index = next(i for i, r in enumerate(rows)
                 if r.find_elements(By.TAG_NAME, 'td')[5].text == 'yes')
    browser.execute_script('arguments[0].focus()', rows[0])
    for _ in range(index):
        browser.switch_to.active_element.send_keys(Keys.ARROW_DOWN)
    browser.switch_to.active_element.send_keys(Keys.ENTER)
    return int(rows[index].get_attribute('data-id'))


def test_selecting_a_motion_plots_it_and_smooth_overlays_the_smoothed_one(browser):
    motion = select_first_valid(browser)
    selected = wait_text(browser, 'selected-id', rf'^{motion} \(configuration 1')
    assert selected.startswith(str(motion))
    title = wait_text(browser, 'plot-title', rf'^{motion}: \d+ poses')
    poses = int(re.search(r': (\d+) poses', title).group(1))
    counts = browser.execute_script(
        'return [Chart.getChart("tilt-chart").data.datasets[0].data.length,'
        ' Chart.getChart("top-chart").data.datasets.length]')
    assert counts == [poses, 2]                        # the mouth path and the glass
    fill(browser, 'smooth-kernels', 20)
    press(browser, 'smooth-btn')
    status = wait_text(browser, 'status', r'smooth: (success|failed)', 30)
    assert status == f'smooth: success: {poses} poses with 20 kernels'
    labels = browser.execute_script(
        'return Chart.getChart("tilt-chart").data.datasets.map(d => d.label)')
    assert labels == ['person', 'smoothed, 20 kernels']


def test_pouring_the_selected_motion_shows_success_and_the_report(browser):
    reports = []
    rospy.Subscriber('/tams_pour/pour_result', String, lambda m: reports.append(json.loads(m.data)))
    motion = int(text_of(browser, 'selected-id').split()[0])
    press(browser, 'pour-btn')
    status = wait_text(browser, 'status', rf'pour motion {motion}: (success|failed)', 240)
    assert status.startswith(f'pour motion {motion}: success: robot poured'), status
    mine = [r for r in reports if r['service'] == '/pour']
    assert mine and mine[-1]['motion'] == motion and mine[-1]['success']
    shown = float(re.search(r'robot poured ([\d.]+) g', status).group(1))
    assert shown == mine[-1]['robot_poured_g'] > 5
    points = browser.execute_script(
        'return Chart.getChart("timeline-chart").data.datasets[0].data.length')
    assert points == len(mine[-1]['timeline']['human_s']) > 10
    assert f'Last pour, motion {motion}' in text_of(browser, 'pour-report')
    if SCREENSHOT:
        browser.execute_script("window.scrollTo({top: 0, behavior: 'instant'})")
        browser.save_screenshot(SCREENSHOT)


def test_a_refusal_shows_the_pourers_reason(browser):
    fill(browser, 'humanly-poured', 600)
    fill(browser, 'humanly-initial', 100)
    press(browser, 'humanly-btn')
    status = wait_text(browser, 'status', r'pour humanly 600 g from 100 g: (success|failed)', 60)
    assert ('failed: refused: 600 g is more than the bottle holds now (100 g the initial '
            'amount)') in status
    assert 'failure' in browser.find_element(By.ID, 'status').get_attribute('class')
    press(browser, 'gripper-open')                      # the bottle is held in the air
    status = wait_text(browser, 'status', r'open the gripper: (success|failed)', 30)
    assert 'failed: refused: not opening: the bottle is held' in status, status


def test_the_stop_button_ends_an_amount_pour_with_the_bottle_upright(browser):
    """The amount card pours through /pourAmount with its phase, scale and prediction; Stop
    (always in the bar) cancels it in the pour, and the page shows why it ended."""
    browser.execute_script("window.scrollTo({top: 0, behavior: 'instant'})")
    fill(browser, 'amount-grams', 120)
    press(browser, 'amount-btn')
    wait_text(browser, 'amount-phase', '^pour$', 180)
    assert float(text_of(browser, 'amount-scale')) > 100          # live: the glass on it
    stop = browser.find_element(By.ID, 'stop-btn')
    # always visible: in the sticky bar, in the window however far the page is scrolled
    top = browser.execute_script('return arguments[0].getBoundingClientRect().top', stop)
    assert stop.is_displayed() and stop.is_enabled() and 0 <= top < 100, top
    stop.click()
    result = wait_text(browser, 'amount-result', r'^(success|failed):', 30)
    assert result.startswith('failed: canceled in pour, the bottle is upright'), result
    wait_text(browser, 'log', r'stop: /pourAmount cancelled', 10)     # Stop's own answer
    points = browser.execute_script(
        'return Chart.getChart("amount-chart").data.datasets[1].data.length')
    assert points > 5                                   # the prediction was plotted


def test_the_page_reconnects_by_itself_when_the_bridge_restarts(browser):
    """bridge.launch respawns the bridge; the page notices the close and connects again."""
    subprocess.run(['rosnode', 'kill', '/bridge'], check=True, capture_output=True)
    wait_text(browser, 'connection', 'disconnected', 30)
    wait_text(browser, 'connection', '^connected$', 60)
    fill(browser, 'show-ids', '3, 1')
    press(browser, 'show-btn')
    wait_text(browser, 'status', r'show trajectories: success: 2 motions shown', 60)
    ids = [r.get_attribute('data-id') for r in
           browser.find_elements(By.CSS_SELECTOR, '#motion-table tbody tr')]
    assert ids == ['3', '1']
