// AudioWorklet: microphone samples at the context rate -> 16 kHz mono PCM16 chunks.
//
// Why a low-pass before decimating: dropping from 48 kHz to 16 kHz folds everything above 8 kHz
// back into the speech band. A 63-tap Hann-windowed sinc at 0.9 x the output Nyquist removes it,
// then linear interpolation picks the output samples at fractional input positions (works for any
// input rate, 44.1 kHz included). Chunks of `chunkMs` (default 20 ms) go to the page with their
// capture time: the audio-context time of the chunk's first sample (less the filter's delay), which
// the page maps to the wall clock.

const TAPS = 63;

function lowPass(ratio) {
  // Cut-off as a fraction of the input rate: 0.9 * (outRate / 2) / inRate.
  const fc = (0.9 * 0.5) / ratio;
  const h = new Float32Array(TAPS);
  const mid = (TAPS - 1) / 2;
  let sum = 0;
  for (let i = 0; i < TAPS; i++) {
    const n = i - mid;
    const sinc = n === 0 ? 2 * fc : Math.sin(2 * Math.PI * fc * n) / (Math.PI * n);
    const hann = 0.5 - 0.5 * Math.cos((2 * Math.PI * i) / (TAPS - 1));
    h[i] = sinc * hann;
    sum += h[i];
  }
  for (let i = 0; i < TAPS; i++) h[i] /= sum; // unity gain at DC
  return h;
}

class PcmResampler extends AudioWorkletProcessor {
  constructor(options) {
    super();
    const opts = (options && options.processorOptions) || {};
    this.outRate = opts.targetRate || 16000;
    this.ratio = sampleRate / this.outRate; // input samples per output sample
    this.passthrough = Math.abs(this.ratio - 1) < 1e-9;
    this.h = lowPass(Math.max(1, this.ratio));
    this.history = new Float32Array(TAPS); // circular buffer of the last TAPS input samples
    this.head = 0;
    this.filtered = []; // filtered input samples not yet consumed by interpolation
    this.pos = 0; // fractional position of the next output sample within `filtered`
    this.chunk = new Int16Array(Math.round((this.outRate * (opts.chunkMs || 20)) / 1000));
    this.fill = 0;
    this.now = 0; // context time of the input sample being processed
    this.chunkStart = 0;
    this.delay = this.passthrough ? 0 : (TAPS - 1) / 2 / sampleRate; // filter group delay, seconds
  }

  filterSample(x) {
    this.history[this.head] = x;
    this.head = (this.head + 1) % TAPS;
    let acc = 0;
    let j = this.head;
    for (let i = 0; i < TAPS; i++) {
      acc += this.h[i] * this.history[j];
      j = j + 1 === TAPS ? 0 : j + 1;
    }
    return acc;
  }

  emit(sample) {
    if (this.fill === 0) this.chunkStart = this.now - this.delay;
    const s = Math.max(-1, Math.min(1, sample));
    this.chunk[this.fill++] = s < 0 ? s * 0x8000 : s * 0x7fff;
    if (this.fill === this.chunk.length) {
      const out = this.chunk.slice(0);
      this.port.postMessage({ pcm: out.buffer, contextTime: this.chunkStart }, [out.buffer]);
      this.fill = 0;
    }
  }

  process(inputs) {
    const input = inputs[0];
    if (!input || input.length === 0) return true;
    const ch = input[0]; // mono: the first channel (the page asks for channelCount 1)
    for (let i = 0; i < ch.length; i++) {
      this.now = currentTime + i / sampleRate;
      if (this.passthrough) {
        this.emit(ch[i]);
        continue;
      }
      this.filtered.push(this.filterSample(ch[i]));
      while (this.pos + 1 < this.filtered.length) {
        const k = Math.floor(this.pos);
        const frac = this.pos - k;
        this.emit(this.filtered[k] * (1 - frac) + this.filtered[k + 1] * frac);
        this.pos += this.ratio;
      }
      // Never drop more than is buffered: when the next output lies beyond the buffer (ratio > 2),
      // `pos` keeps pointing past its end and the samples still to come are counted against it.
      const drop = Math.min(Math.floor(this.pos), this.filtered.length);
      if (drop > 0) {
        this.filtered.splice(0, drop);
        this.pos -= drop;
      }
    }
    return true;
  }
}

registerProcessor("pcm-resampler", PcmResampler);
