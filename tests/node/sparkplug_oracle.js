// Eclipse Tahu's own Sparkplug B codec (npm "sparkplug-payload") as the oracle for toolposed's
// Sparkplug payloads: it decodes what a subscriber received and encodes the commands a test sends.
//
//   node sparkplug_oracle.js decode < LINES   each line "TOPIC HEX" (mosquitto_sub -F '%t %x');
//                                             prints one JSON line per message:
//                                             {"topic", "payload"} or {"topic", "error"}
//   node sparkplug_oracle.js encode JSON      prints the hex of the payload JSON describes
//                                             ({"timestamp", "metrics": [{"name", "type", "value"}]})
//
// 64-bit values (Long) are printed as decimal strings, so that none loses precision in JSON.
'use strict';

const sparkplug = require('sparkplug-payload').get('spBv1.0');
const Long = require('long');

function plain(key, value) {
  if (value instanceof Long || (value && typeof value === 'object' && 'low' in value && 'high' in value &&
                                'unsigned' in value)) {
    return Long.fromValue(value).toString();
  }
  if (value instanceof Uint8Array) return Buffer.from(value).toString('hex');
  return value;
}

const mode = process.argv[2];
if (mode === 'encode') {
  const payload = JSON.parse(process.argv[3]);
  process.stdout.write(Buffer.from(sparkplug.encodePayload(payload)).toString('hex') + '\n');
} else if (mode === 'decode') {
  const input = require('fs').readFileSync(0, 'utf8');
  for (const line of input.split('\n')) {
    if (!line.trim()) continue;
    const space = line.lastIndexOf(' ');
    const topic = line.slice(0, space);
    const hex = line.slice(space + 1);
    try {
      const payload = sparkplug.decodePayload(Buffer.from(hex, 'hex'));
      process.stdout.write(JSON.stringify({ topic, payload }, plain) + '\n');
    } catch (e) {
      process.stdout.write(JSON.stringify({ topic, error: String(e) }) + '\n');
    }
  }
} else {
  process.stderr.write('usage: sparkplug_oracle.js decode < LINES | encode JSON\n');
  process.exit(2);
}
