// The linked plots beside the scene: one uPlot chart per metric, every run a series, a cursor
// at the replay's time; a click on a chart seeks the replay there.

import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';

export const RUN_COLORS = ['#1f3b73', '#e07b00'];

const PLOTS = [
  { key: 'e_q', title: 'e_q: horizontal tracking error [m]' },
  { key: 'e_h', title: 'e_h: altitude tracking error [m]' },
  { key: 'lambda2', title: 'λ2: algebraic connectivity' },
  { key: 'min_separation', title: 'min separation [m]' },
];

/** NaN (undefined in the run, e.g. lambda2 above its size limit) becomes a gap. */
function withGaps(values) {
  return Array.from(values, (v) => (Number.isFinite(v) ? v : null));
}

export class Plots {
  constructor(container, runs, onSeek) {
    this.charts = [];
    this.time = 0;
    const width = Math.max(container.clientWidth - 8, 200);
    const key = document.createElement('div');
    key.className = 'plot-key';
    runs.forEach((run, k) => {
      const item = document.createElement('span');
      item.style.color = RUN_COLORS[k];
      item.textContent = `━ ${run.label}`;
      key.appendChild(item);
    });
    const hint = document.createElement('span');
    hint.className = 'hint';
    hint.textContent = 'click a plot to seek';
    key.appendChild(hint);
    container.appendChild(key);
    for (const plot of PLOTS) {
      const box = document.createElement('div');
      box.className = 'plot';
      container.appendChild(box);
      const data = uPlot.join(runs.map((run) => [Array.from(run.series.t), withGaps(run.series[plot.key])]));
      const chart = new uPlot(
        {
          title: plot.title,
          width,
          height: 150,
          cursor: { sync: { key: 'wingflock' }, drag: { x: false, y: false } },
          legend: { show: false },
          scales: { x: { time: false } },
          axes: [{ label: 't [s]', size: 36 }, { size: 50 }],
          series: [
            {},
            ...runs.map((run, k) => ({
              label: run.label, stroke: RUN_COLORS[k], width: 1.5, spanGaps: false,
            })),
          ],
          hooks: { draw: [(u) => this.drawCursor(u)] },
        },
        data,
        box);
      chart.over.addEventListener('click', (e) => {
        const t = chart.posToVal(e.offsetX, 'x');
        if (Number.isFinite(t)) onSeek(t);
      });
      chart.over.dataset.plot = plot.key;
      this.charts.push(chart);
    }
  }

  /** A vertical red line at the replay's time. */
  drawCursor(u) {
    const x = u.valToPos(this.time, 'x', true);
    const { top, height } = u.bbox;
    const ctx = u.ctx;
    ctx.save();
    ctx.strokeStyle = '#d62728';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, top);
    ctx.lineTo(x, top + height);
    ctx.stroke();
    ctx.restore();
  }

  setTime(t) {
    this.time = t;
    for (const chart of this.charts) chart.redraw(false, false);
  }
}
