#!/usr/bin/env node
// Runs the Khronos glTF-Validator (npm package gltf-validator, installed into tests/js/node_modules
// by `scripts/install-deps.sh --tests`) on binary glTF files.
//
// Usage: node tests/js/validate_gltf.mjs FILE.glb [FILE2.glb ...]
//
// Prints one JSON object per file on its own line, in argument order:
//   {"file", "validator", "errors", "warnings", "infos", "hints",
//    "messages": [{"severity", "code", "where", "message"}, ...], "messagesOmitted"}
// where "messages" lists the file's errors and warnings (at most kMaxMessages of them; the rest
// are counted in "messagesOmitted"). Every file is read as GLB, whatever its name.
// Exit code: 0 when every file has no error and no warning, 1 otherwise; 2 (one line on stderr,
// naming the file, and nothing validated) when there is no argument or a file cannot be read.

import { readFileSync, statSync } from 'node:fs';

const kMaxMessages = 50;
const kSeverityNames = ['error', 'warning', 'info', 'hint'];

function usageError(text) {
  process.stderr.write(`validate_gltf: ${text}\n`);
  process.exitCode = 2;
}

/// The library's report as our one-line summary.
function summary(file, report) {
  const issues = report.issues ?? {};
  const serious = (issues.messages ?? []).filter((m) => m.severity === 0 || m.severity === 1);
  const messages = serious.slice(0, kMaxMessages).map((m) => ({
    severity: kSeverityNames[m.severity],
    code: m.code,
    where: m.pointer ?? (m.offset !== undefined ? `byte ${m.offset}` : ''),
    message: m.message,
  }));
  return {
    file,
    validator: report.validatorVersion ?? '',
    errors: issues.numErrors ?? 0,
    warnings: issues.numWarnings ?? 0,
    infos: issues.numInfos ?? 0,
    hints: issues.numHints ?? 0,
    messages,
    messagesOmitted: serious.length - messages.length,
  };
}

async function main(files) {
  const usage = 'usage: validate_gltf.mjs FILE.glb [FILE2.glb ...]';
  const option = files.find((f) => f.startsWith('-'));
  if (option !== undefined) {
    usageError(`unknown option '${option}'; ${usage}`);
    return;
  }
  if (files.length === 0) {
    usageError(usage);
    return;
  }
  // Every file is read before anything is validated, so a bad argument gives exit 2 alone.
  const contents = [];
  for (const file of files) {
    let stat;
    try {
      stat = statSync(file);
    } catch {
      usageError(`${file}: file not found; check the path`);
      return;
    }
    if (!stat.isFile()) {
      usageError(`${file}: is not a regular file; pass the path of a .glb`);
      return;
    }
    try {
      contents.push(new Uint8Array(readFileSync(file)));
    } catch (e) {
      usageError(`${file}: cannot be read (${e.code ?? e.message})`);
      return;
    }
  }

  let validator;
  try {
    const module = await import('gltf-validator');
    validator = typeof module.validateBytes === 'function' ? module : module.default;
  } catch {
    usageError('the npm package gltf-validator is not installed in tests/js; ' +
               'run scripts/install-deps.sh --tests');
    return;
  }

  let clean = true;
  for (let i = 0; i < files.length; ++i) {
    let line;
    try {
      const report = await validator.validateBytes(contents[i], {
        uri: files[i],
        format: 'glb',
        maxIssues: 0,  // no limit, so the counts are complete
        writeTimestamp: false,
      });
      line = summary(files[i], report);
    } catch (e) {
      // The library rejects only inputs it cannot start on; that is an error of the file.
      const text = String(e?.message ?? e).replace(/\s+/g, ' ').trim();
      line = {
        file: files[i], validator: validator.version(), errors: 1, warnings: 0, infos: 0, hints: 0,
        messages: [{ severity: 'error', code: 'VALIDATOR_REJECTED', where: '', message: text }],
        messagesOmitted: 0,
      };
    }
    if (line.errors > 0 || line.warnings > 0) clean = false;
    process.stdout.write(`${JSON.stringify(line)}\n`);
  }
  process.exitCode = clean ? 0 : 1;
}

await main(process.argv.slice(2));
