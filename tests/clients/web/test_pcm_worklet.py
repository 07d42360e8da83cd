"""The page's AudioWorklet resampler, run by headless Chromium in an OfflineAudioContext.

The worklet is the only path from a browser microphone to the recogniser, so its rate must be exact:
a resampler that emits too many samples per second slows the speech down and lowers its pitch, and
the recogniser then hears other words (an early version consumed only two input samples per output
at 44.1 and 48 kHz, stretching speech by 1.38x and 1.5x). Here known tones go through the worklet
rendered faster than real time, and the test measures what came out: the sample count per second of
input, the tone's frequency, its level, and how much of a tone above the output Nyquist survives.
"""

from __future__ import annotations

import functools
import http.server
import shutil
import threading
from collections.abc import Iterator

import numpy as np
import pytest
from selenium import webdriver
from selenium.webdriver.chrome.service import Service as DriverService

from clients.web import page_dir

CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
OUT_RATE = 16000
CHUNK = 320  # 20 ms at 16 kHz, the page's chunk

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None or CHROMEDRIVER is None,
        reason="Debian chromium and chromium-driver are not installed (make setup installs them)",
    ),
]

# Renders `seconds` of a sine at `freq` Hz and amplitude `amp` at the context rate `rate` through
# the worklet and returns every PCM16 sample it posted, in order.
_RENDER = """
const [rate, freq, amp, seconds, done] = arguments;
(async () => {
  const ctx = new OfflineAudioContext(1, Math.round(rate * seconds), rate);
  await ctx.audioWorklet.addModule(new URL("./pcm-worklet.js", location.href));
  const node = new AudioWorkletNode(ctx, "pcm-resampler", {
    numberOfInputs: 1, numberOfOutputs: 0, channelCount: 1, channelCountMode: "explicit",
    processorOptions: { targetRate: 16000, chunkMs: 20 },
  });
  const chunks = [];
  node.port.onmessage = (m) => chunks.push(new Int16Array(m.data.pcm));
  const osc = new OscillatorNode(ctx, { frequency: freq });
  const gain = new GainNode(ctx, { gain: amp });
  osc.connect(gain).connect(node);
  osc.start();
  await ctx.startRendering();
  await new Promise((r) => setTimeout(r, 300));  // let the last port messages arrive
  const out = [];
  for (const c of chunks) for (const s of c) out.push(s);
  done(out);
})().catch((e) => done("error: " + e));
"""


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


@pytest.fixture(scope="module")
def page_url() -> Iterator[str]:
    handler = functools.partial(_QuietHandler, directory=str(page_dir()))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/index.html"
    finally:
        server.shutdown()
        server.server_close()


@pytest.fixture(scope="module")
def browser(page_url: str) -> Iterator[webdriver.Chrome]:
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(arg)
    driver = webdriver.Chrome(options=options, service=DriverService(executable_path=CHROMEDRIVER))
    driver.set_script_timeout(60)
    try:
        driver.get(page_url)
        yield driver
    finally:
        driver.quit()


def _render(browser: webdriver.Chrome, rate: int, freq: float, amp: float, seconds: float) -> np.ndarray:
    out = browser.execute_async_script(_RENDER, rate, freq, amp, seconds)
    assert not isinstance(out, str), out
    return np.asarray(out, dtype=np.float64) / 32768.0


def _peak_hz(x: np.ndarray) -> float:
    spectrum = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    return float(np.fft.rfftfreq(x.size, 1 / OUT_RATE)[np.argmax(spectrum)])


@pytest.mark.parametrize("rate", [16000, 22050, 44100, 48000])
def test_sixteen_thousand_samples_per_second_of_input_at_the_tones_frequency(
    browser: webdriver.Chrome, rate: int
) -> None:
    seconds = 2.0
    x = _render(browser, rate, 1000.0, 0.5, seconds)
    # Whole chunks only: everything but the last partial chunk (and the filter's warm-up) comes out.
    assert abs(x.size - seconds * OUT_RATE) <= CHUNK, (rate, x.size)
    assert x.size % CHUNK == 0
    steady = x[OUT_RATE // 10 :]  # past the filter's warm-up
    assert abs(_peak_hz(steady) - 1000.0) < 5.0, (rate, _peak_hz(steady))
    rms = float(np.sqrt(np.mean(steady**2)))
    assert rms == pytest.approx(0.5 / np.sqrt(2), rel=0.05)  # unity gain in the pass band


@pytest.mark.parametrize("rate", [44100, 48000])
def test_a_tone_above_the_output_nyquist_does_not_fold_into_speech(
    browser: webdriver.Chrome, rate: int
) -> None:
    x = _render(browser, rate, 11000.0, 0.5, 1.0)[OUT_RATE // 10 :]
    rms = float(np.sqrt(np.mean(x**2)))
    assert rms < 0.01 * 0.5 / np.sqrt(2), rms  # at least 40 dB down: 11 kHz would alias to 5 kHz
