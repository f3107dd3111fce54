// Bundles the viewer (three.js, uPlot, our modules) and inlines it into one HTML template,
// dist/viewer.html, whose data placeholder `wingflock view` fills with a run's replay payload.
// Usage: node build.mjs [OUTPUT_FILE]
import * as esbuild from 'esbuild';
import { mkdirSync, readFileSync, writeFileSync, renameSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const output = process.argv[2] ?? join(here, 'dist', 'viewer.html');
const placeholder = '__WINGFLOCK_DATA__';

const result = await esbuild.build({
  entryPoints: [join(here, 'src', 'main.js')],
  bundle: true,
  minify: true,
  format: 'iife',
  target: 'es2020',
  outdir: 'out',
  write: false,
  legalComments: 'none',
  logLevel: 'warning',
});
const file = (ext) => result.outputFiles.find((f) => f.path.endsWith(ext)).text;
// Inline scripts end at the first "</script"; esbuild escapes it in strings, but make sure.
const js = file('.js').replaceAll('</script', '<\\/script');
const css = file('.css').replaceAll('</style', '<\\/style');
if (js.includes(placeholder) || css.includes(placeholder)) {
  throw new Error(`the bundle contains the data placeholder ${placeholder}`);
}
const template = readFileSync(join(here, 'src', 'template.html'), 'utf8');
const html = template.replace('/*WINGFLOCK_CSS*/', () => css).replace('/*WINGFLOCK_JS*/', () => js);
if (html.split(placeholder).length !== 2) throw new Error('the template needs exactly one data placeholder');
mkdirSync(dirname(output), { recursive: true });
writeFileSync(`${output}.partial`, html);
renameSync(`${output}.partial`, output);
console.log(`viewer: ${output} (${(html.length / 1024).toFixed(0)} KiB)`);
