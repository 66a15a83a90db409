"""Headless Chromium on the package's page (Debian's chromium and chromedriver, driven by
Selenium), for the rostest suites that use the page: open it, read and wait for an element's
text, fill a field, press a button as a user would."""
import os
import re
import tempfile

from selenium import webdriver
from selenium.common.exceptions import TimeoutException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

PAGE = 'http://127.0.0.1:8000/'


def open_page(url=PAGE, idle=False):
    """Chromium on ``url``; ``idle``: every process of the browser in the idle scheduling
    class, which runs only on a core nothing else wants, as a page on another machine would
    not take the cell's cores (a nice value does not hold: run as root, Chromium raises its
    own to -8)."""
    options = webdriver.ChromeOptions()
    options.binary_location = '/usr/bin/chromium'
    for flag in ('--headless=new', '--no-sandbox', '--disable-dev-shm-usage', '--disable-gpu',
                 '--window-size=1400,1300'):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(_idle('/usr/bin/chromedriver') if idle
                                              else '/usr/bin/chromedriver'), options=options)
    driver.get(url)
    return driver


def _idle(executable):
    """A script that runs ``executable`` in the idle scheduling class (SCHED_IDLE, which its
    children inherit)."""
    fd, path = tempfile.mkstemp(prefix='idle_chromedriver_', suffix='.sh')
    with os.fdopen(fd, 'w') as f:
        f.write(f'#!/bin/sh\nexec chrt --idle 0 {executable} "$@"\n')
    os.chmod(path, 0o755)
    return path


def page_errors(driver):
    """The page's script errors (a refused WebSocket while the bridge restarts is expected)."""
    return [e for e in driver.get_log('browser') if e['level'] == 'SEVERE'
            and 'ERR_CONNECTION_REFUSED' not in e['message']]


def text_of(driver, element_id):
    return driver.find_element(By.ID, element_id).text


def wait_text(driver, element_id, pattern, timeout=30):
    """Until the element's text matches ``pattern``; its text."""
    try:
        WebDriverWait(driver, timeout, 0.1).until(
            lambda d: re.search(pattern, text_of(d, element_id)))
    except TimeoutException:
        raise AssertionError(f'#{element_id} is {text_of(driver, element_id)!r}, never '
                             f'matched {pattern!r} in {timeout} s') from None
    return text_of(driver, element_id)


def fill(driver, element_id, value):
    field = driver.find_element(By.ID, element_id)
    field.clear()
    field.send_keys(str(value))


def press(driver, element_id):
    """The button, scrolled into view, clicked as a user would."""
    button = driver.find_element(By.ID, element_id)
    driver.execute_script('arguments[0].scrollIntoView({block: "center", behavior: "instant"})',
                          button)
    WebDriverWait(driver, 10, 0.1).until(lambda d: button.is_enabled())
    button.click()
