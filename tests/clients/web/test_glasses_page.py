"""The browser glasses page end to end in headless Chromium with a fake camera and microphone.

The camera is a y4m made from a rendered simulator frame, the microphone one of the shipped
espeak-ng WAVs (padded with silence, looped by Chromium). The page runs its real getUserMedia,
canvas JPEG and AudioWorklet resampling path against the real service: the test asserts that a real
transcript of the spoken sentence and a response appear in the page and in the session's trace,
that the page reconnects after its connection drops, and that push-to-talk sends audio only while
the talk button is held.
"""

from __future__ import annotations

import re
import shutil
import time
import wave
from collections.abc import Iterator
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest
from selenium import webdriver
from selenium.common.exceptions import TimeoutException
from selenium.webdriver.chrome.service import Service as DriverService
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

from clients.sim import AssemblyState, CameraSpec, Renderer, load_world
from clients.web import page_dir
from protocols import Topic
from protocols.traces import read_trace
from tests.helpers.service import RunningService, running_service

CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
WAV = (
    Path(__file__).resolve().parents[3] / "clients" / "sim" / "audio" / "q_next_step.wav"
)  # "What is the next step?"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None or CHROMEDRIVER is None,
        reason="Debian chromium and chromium-driver are not installed (make setup installs them)",
    ),
]


def write_y4m(path: Path, rgb: np.ndarray, frames: int = 10, fps: int = 5) -> None:
    """A 4:2:0 YUV4MPEG2 file of one still image (Chromium loops it as the fake camera)."""
    h, w = rgb.shape[:2]
    i420 = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2YUV_I420).tobytes()
    with path.open("wb") as f:
        f.write(f"YUV4MPEG2 W{w} H{h} F{fps}:1 Ip A1:1 C420jpeg\n".encode("ascii"))
        for _ in range(frames):
            f.write(b"FRAME\n" + i420)


def write_padded_wav(source: Path, out: Path, silence_s: float = 4.0) -> None:
    """The spoken WAV followed by silence, so the looping fake microphone speaks every few seconds."""
    with wave.open(str(source), "rb") as w:
        params, pcm = w.getparams(), w.readframes(w.getnframes())
    with wave.open(str(out), "wb") as o:
        o.setparams(params)
        o.writeframes(pcm + b"\0\0" * int(params.framerate * silence_s))


@pytest.fixture
def media(tmp_path: Path) -> tuple[Path, Path]:
    with Renderer(load_world(), width=320, height=240) as renderer:
        res = renderer.render(
            AssemblyState(parts={"housing_t5": "placed"}),
            CameraSpec.orbit(yaw_deg=0, elevation_deg=45, distance_m=0.4),
        )
    video, audio = tmp_path / "camera.y4m", tmp_path / "microphone.wav"
    write_y4m(video, res.rgb)
    write_padded_wav(WAV, audio)
    return video, audio


@pytest.fixture
def service(tmp_path: Path) -> Iterator[RunningService]:
    overrides = {"zenoh_enabled": False, "glasses_page": page_dir()}
    with running_service(tmp_path / "traces", **overrides) as svc:
        yield svc


@pytest.fixture
def browser(media: tuple[Path, Path]) -> Iterator[webdriver.Chrome]:
    video, audio = media
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--use-fake-device-for-media-stream",
        "--use-fake-ui-for-media-stream",
        f"--use-file-for-fake-video-capture={video}",
        f"--use-file-for-fake-audio-capture={audio}",
        "--autoplay-policy=no-user-gesture-required",
    ):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=DriverService(executable_path=CHROMEDRIVER))
    try:
        yield driver
    finally:
        driver.quit()


def _state(driver: webdriver.Chrome) -> dict:
    return driver.execute_script("return window.inspectGlasses ? window.inspectGlasses.state : null;") or {}


def _duration_s(path: Path) -> float:
    with wave.open(str(path), "rb") as w:
        return w.getnframes() / w.getframerate()


def _words(text: str) -> str:
    return re.sub(r"[^a-z ]", "", text.lower())


def test_page_streams_camera_and_microphone_and_shows_transcript_and_response(
    service: RunningService, browser: webdriver.Chrome, media: tuple[Path, Path]
) -> None:
    microphone = media[1]
    assert httpx.get(f"{service.http}/glasses", follow_redirects=True).status_code == 200
    browser.get(f"{service.http}/glasses?fps=4&task=gearbox")
    browser.find_element(By.ID, "start").click()
    wait = WebDriverWait(browser, 180, poll_frequency=0.5)

    wait.until(lambda d: any("next step" in _words(t) for t in _state(d).get("transcripts", [])))
    wait.until(lambda d: len(_state(d).get("responses", [])) > 0)
    state = _state(browser)
    assert state["framesSent"] > 0 and state["audioSent"] > 0
    assert browser.execute_script("return window.inspectGlasses.microphoneRate();") > 0
    # What the operator sees: the transcript and the response in the page itself.
    transcripts = [li.text for li in browser.find_elements(By.CSS_SELECTOR, "#transcripts li")]
    responses = [li.text for li in browser.find_elements(By.CSS_SELECTOR, "#responses li")]
    assert any("next step" in _words(t) for t in transcripts)
    assert responses and all(responses)
    assert browser.find_element(By.ID, "status").get_attribute("data-status") == "connected"
    first_session = state["session"]

    # The confirm button answers the claim the page is asking about.
    wait.until(lambda d: _state(d).get("pendingClaim"))
    pending = _state(browser)["pendingClaim"]
    browser.find_element(By.ID, "confirm").click()
    # ... and the page shows it done: seen (supported) or done but not shown by the frame yet
    row = f'#claims tr[data-claim="{pending}"] td:nth-child(2)'
    wait.until(
        lambda d: (
            d.find_element(By.CSS_SELECTOR, row).text in ("supported", "insufficient (done, not in view)")
        )
    )

    # A dropped connection: the page reconnects by itself and keeps streaming.
    browser.execute_script("window.inspectGlasses.drop();")
    wait.until(lambda d: _state(d).get("connections", 0) >= 2 and _state(d).get("status") == "connected")
    sent = _state(browser)["framesSent"]
    wait.until(lambda d: _state(d)["framesSent"] > sent)

    # Push-to-talk: with hands-free off no audio leaves the page (frames are the clock: 2 s at
    # 4 fps), holding the talk button sends it, releasing sends input_audio.commit.
    browser.find_element(By.ID, "hands-free").click()
    audio, frames = _state(browser)["audioSent"], _state(browser)["framesSent"]
    wait.until(lambda d: _state(d)["framesSent"] >= frames + 8)
    assert _state(browser)["audioSent"] == audio
    heard = len(_state(browser)["transcripts"])
    talk = browser.find_element(By.ID, "talk")
    # The hold starts anywhere in the microphone's loop, so it must span a loop plus a sentence
    # (two loops here) to hold one whole sentence; the release then commits whatever is left.
    hold_chunks = round(2 * _duration_s(microphone) / 0.02)  # 20 ms chunks
    ActionChains(browser).click_and_hold(talk).perform()
    wait.until(lambda d: _state(d)["audioSent"] >= audio + hold_chunks)
    ActionChains(browser).release(talk).perform()
    # The committed segment starts wherever the hold began in the loop; at some of those cuts the
    # bundled tiny.en hears "what is the next tab?" (the live evaluation's streamed sessions hear it
    # too), so the check here is that the held sentence was transcribed, not the recogniser's luck.
    try:
        wait.until(lambda d: any("what is the next" in _words(t) for t in _state(d)["transcripts"][heard:]))
    except TimeoutException:
        state = _state(browser)
        pytest.fail(f"no 'what is the next' after push-to-talk: transcripts {state['transcripts'][heard:]!r}, "
                    f"audio sent {state['audioSent'] - audio} chunks, status {state.get('status')!r}")  # fmt: skip
    browser.find_element(By.ID, "stop").click()
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors  # no script errors, no failed asset loads

    # The same transcript and a response in the first session's trace.
    trace = service.config.trace_dir / f"{first_session}.mcap"
    deadline = time.monotonic() + 60
    while True:
        records = list(read_trace(trace)) if trace.exists() else []
        finals = [r.message for r in records if r.topic == Topic.SPEECH_TRANSCRIPT]
        asked = {t.utterance_id for t in finals if "next step" in _words(t.text)}
        said = [r.message for r in records if r.topic == Topic.DIALOGUE_RESPONSE]
        answers = [r for r in said if r.utterance_id in asked]
        feedback = [r.message for r in records if r.topic == Topic.DIALOGUE_FEEDBACK]
        if answers and feedback:
            break
        assert time.monotonic() < deadline, (
            f"trace: transcripts {finals}, responses {said}, feedback {feedback}"
        )
        time.sleep(0.2)  # polling a file being written, with a deadline
    assert any(r.topic == Topic.GLASSES_IMAGE for r in records)
    audio_chunks = [r.message for r in records if r.topic == Topic.GLASSES_AUDIO]
    assert audio_chunks and all(a.sample_rate == 16000 for a in audio_chunks)
    # Real time: consecutive chunks are as far apart on the capture clock as they are long, so
    # the page sends 16,000 samples per second of speech (not a stretched, slowed-down copy).
    spacing_ms = np.median(np.diff([a.t_ns for a in audio_chunks])) / 1e6
    assert spacing_ms == pytest.approx(len(audio_chunks[0].data) / 2 / 16, abs=0.5)
    assert any(r.text in responses for r in answers)  # the answer the page showed
    assert feedback[0].claim == pending and feedback[0].value == "confirm" and feedback[0].source == "button"
