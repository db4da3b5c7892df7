// node-canopen (npm "canopen", another CANopen implementation) as the oracle for toolpose's EDS
// reader: it writes drive descriptions the way it writes its own files, and reads any file's
// transmit PDOs with its own parser.
//
//   node eds_oracle.js write DIR     writes DIR/nc-servo.eds and DIR/nc-encoder.eds
//   node eds_oracle.js read FILE...  prints one JSON line per file: {"file", "tpdos"} or {"file", "error"}
//   node eds_oracle.js frames FILE N  sends every TPDO N times with node-canopen's PDO protocol,
//                                    values running through each type's extremes; prints per
//                                    frame {"line" (candump -l), "values" {"0x6064": ...}}
//
// "tpdos" has the shape of `toolpose decode --check --eds FILE`'s nodes[0].tpdos: TPDO1-4
// (0x1800-0x1803, the ones toolpose reads), valid ones only, each mapping entry as
// {"object", "bits", "type"} (a dummy entry has object null and its data type's name).
'use strict';

const path = require('path');
const { Eds } = require('canopen/source/eds.js');
const { AccessType, DataType, ObjectType } = require('canopen/source/types.js');
const { Pdo } = require('canopen/source/protocol/pdo.js');

function variable(eds, index, name, dataType) {
    return eds.addEntry(index, {
        parameterName: name, objectType: ObjectType.VAR, dataType,
        accessType: AccessType.READ_ONLY, pdoMapping: true,
    });
}

function write(dir) {
    // A CiA 402 servo drive: position and statusword on SYNC, velocity, mode and torque beside.
    const servo = new Eds();
    const position = variable(servo, 0x6064, 'Position actual value', DataType.INTEGER32);
    const status = variable(servo, 0x6041, 'Statusword', DataType.UNSIGNED16);
    const velocity = variable(servo, 0x606C, 'Velocity actual value', DataType.INTEGER32);
    const mode = variable(servo, 0x6061, 'Modes of operation display', DataType.INTEGER8);
    const torque = variable(servo, 0x6077, 'Torque actual value', DataType.INTEGER16);
    servo.addTransmitPdo({ cobId: 0x181, transmissionType: 1, dataObjects: [position, status] },
        { saveDefault: true });
    servo.addTransmitPdo({ cobId: 0x281, transmissionType: 1, dataObjects: [velocity, mode, torque] },
        { saveDefault: true });
    servo.save(path.join(dir, 'nc-servo.eds'));

    // An encoder with manufacturer objects: a record's sub-objects, 64-bit and float values, an
    // event-driven PDO and one that is not valid (COB-ID bit 31).
    const enc = new Eds();
    const record = enc.addEntry(0x2001, { parameterName: 'Encoder channel', objectType: ObjectType.RECORD });
    const turns = record.addSubObject(1, {
        parameterName: 'Turns', dataType: DataType.INTEGER16, accessType: AccessType.READ_ONLY, pdoMapping: true,
    });
    const flags = record.addSubObject(2, {
        parameterName: 'Flags', dataType: DataType.UNSIGNED8, accessType: AccessType.READ_ONLY, pdoMapping: true,
    });
    const counts = variable(enc, 0x2100, 'Counts', DataType.UNSIGNED32);
    const angle = variable(enc, 0x2200, 'Angle', DataType.REAL32);
    const total = variable(enc, 0x2300, 'Total counts', DataType.INTEGER64);
    const pos = variable(enc, 0x6064, 'Position actual value', DataType.INTEGER32);
    enc.addTransmitPdo({ cobId: 0x190, transmissionType: 254, dataObjects: [turns, flags, counts] },
        { saveDefault: true });
    enc.addTransmitPdo({ cobId: 0x290, transmissionType: 1, dataObjects: [angle, pos] }, { saveDefault: true });
    enc.addTransmitPdo({ cobId: 0x80000390, transmissionType: 1, dataObjects: [counts] }, { saveDefault: true });
    enc.addTransmitPdo({ cobId: 0x490, transmissionType: 2, dataObjects: [total] }, { saveDefault: true });
    enc.save(path.join(dir, 'nc-encoder.eds'));
}

const DUMMY_TYPES = { 1: 'BOOLEAN', 2: 'INTEGER8', 3: 'INTEGER16', 4: 'INTEGER32', 5: 'UNSIGNED8', 6: 'UNSIGNED16', 7: 'UNSIGNED32' };

function objectName(index, sub) {
    const hex = (n, w) => n.toString(16).toUpperCase().padStart(w, '0');
    return sub ? `0x${hex(index, 4)}sub${sub.toString(16).toUpperCase()}` : `0x${hex(index, 4)}`;
}

function read(file) {
    const eds = Eds.fromFile(file);
    const tpdos = [];
    for (let n = 0; n < 4; ++n) {
        if (!eds.getEntry(0x1800 + n)) continue;
        const pdo = eds._parsePdo(0x1800 + n);  // node-canopen's own reading: COB-ID, validity, objects
        if (!pdo) continue;
        const map = eds.getEntry(0x1A00 + n);
        const mapping = [];
        for (let i = 1; i <= map[0].value; ++i) {
            const raw = map[i].raw;
            const bits = raw.readUInt8(0);
            const sub = raw.readUInt8(1);
            const index = raw.readUInt16LE(2);
            if (index >= 1 && index <= 7) {
                mapping.push({ object: null, bits, type: DUMMY_TYPES[index] });
                continue;
            }
            let obj = eds.getEntry(index);
            if (obj && sub) obj = obj[sub];
            if (!obj) throw new Error(`TPDO${n + 1} maps ${objectName(index, sub)}, which the file lacks`);
            mapping.push({ object: objectName(index, sub), bits, type: obj.dataTypeString });
        }
        // node-canopen's list of mapped objects (it leaves dummies out) must be the same objects.
        const named = mapping.filter((m) => m.object !== null).map((m) => m.object);
        const its = pdo.dataObjects.map((o) => objectName(o.index, o.subIndex));
        if (JSON.stringify(named) !== JSON.stringify(its))
            throw new Error(`TPDO${n + 1}: node-canopen maps ${its}, the mapping entries say ${named}`);
        tpdos.push({
            number: n + 1, cob_id: pdo.cobId, extended: false,
            transmission_type: pdo.transmissionType, mapping,
        });
    }
    return tpdos;
}

// Values of each type, from its extremes in: the k-th frame takes the k-th (cyclically).
function sample(type, k) {
    const signed = (bits) => [-(2n ** BigInt(bits - 1)), 2n ** BigInt(bits - 1) - 1n, -1n, 0n, 37n, -12345n % (2n ** BigInt(bits - 1))];
    const unsigned = (bits) => [0n, 2n ** BigInt(bits) - 1n, 1n, 0xA5n % (2n ** BigInt(bits)), 2n ** BigInt(bits - 1)];
    const pick = (list) => list[k % list.length];
    switch (type) {
        case DataType.INTEGER8: return Number(pick(signed(8)));
        case DataType.INTEGER16: return Number(pick(signed(16)));
        case DataType.INTEGER32: return Number(pick(signed(32)));
        case DataType.INTEGER64: return pick(signed(64));
        case DataType.UNSIGNED8: return Number(pick(unsigned(8)));
        case DataType.UNSIGNED16: return Number(pick(unsigned(16)));
        case DataType.UNSIGNED32: return Number(pick(unsigned(32)));
        case DataType.UNSIGNED64: return pick(unsigned(64));
        case DataType.REAL32: return pick([0, -1.5, 3.4028234663852886e38, 1e-7, 123.456, -0.0]);
        case DataType.REAL64: return pick([0, -1.5, 1.7976931348623157e308, 5e-324, Math.PI]);
        default: throw new Error(`no samples for data type ${type}`);
    }
}

function frames(file, count) {
    const eds = Eds.fromFile(file);
    const pdo = new Pdo(eds);
    const sent = [];
    pdo.on('message', ({ id, data }) => sent.push({ id, data }));
    pdo.start();
    const hex = (n, w) => n.toString(16).toUpperCase().padStart(w, '0');
    let frame = 0;
    for (let k = 0; k < count; ++k) {
        for (const [cobId, tpdo] of Object.entries(pdo.transmitMap)) {
            const values = {};
            for (const obj of tpdo.dataObjects) {
                obj.value = sample(obj.dataType, k);
                values[objectName(obj.index, obj.subIndex)] = String(obj.value);  // as it reads back
            }
            sent.length = 0;
            pdo.write(Number(cobId));
            for (const { id, data } of sent) {
                const time = `(${1000 + k}.${String(++frame).padStart(6, '0')})`;
                console.log(JSON.stringify({ line: `${time} can0 ${hex(id, 3)}#${data.toString('hex').toUpperCase()}`, values }));
            }
        }
    }
    pdo.stop();
}

const [command, ...args] = process.argv.slice(2);
if (command === 'write' && args.length === 1) {
    write(args[0]);
} else if (command === 'read') {
    for (const file of args) {
        try {
            console.log(JSON.stringify({ file, tpdos: read(file) }));
        } catch (e) {
            console.log(JSON.stringify({ file, error: e.message }));
        }
    }
} else if (command === 'frames' && args.length === 2) {
    frames(args[0], Number(args[1]));
} else {
    console.error('usage: eds_oracle.js write DIR | read FILE... | frames FILE N');
    process.exit(2);
}
