"""Every genuine third-party sample in ../shared/protocol-samples (beside the repository; see its
README.md) through the parser it names, judged by its class:

* valid, derived: decodes, and every ``## expect`` key matches (floats to 1e-9 relative);
* source-error, no-checksum: rejected with ParseError;
* no-data: rejected with ParseError, or decoded with None for the blank measurement (never an
  invented number);
* unsupported, legacy, wrong-sensor: ParseError, or a decode that matches every expect key (a
  decode of a sample without expect keys cannot be shown correct, so it fails).

A sample names its parser as ``<module>.<function>``; ``wl`` is the samples' name for
``rov_bridge.waterlinked`` (there is no module ``wl``): the mapping is explicit in PARSERS.
Sample texts that are not a line of the protocol (``prom=... d1= d2= order=``, ``u=``, ``us=``,
IMC hex) are turned into the call's arguments by ARGUMENTS.
"""

import ast
import math
import os
import re
from collections import Counter

import numpy as np
import pytest

from rov_bridge import ParseError, bar30, imc, nmea, pwm, waterlinked

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLES = os.path.join(os.path.dirname(ROOT), 'shared', 'protocol-samples')

#: the samples' ``parser=`` -> our function. Every name exists in our modules except the module
#: alias ``wl`` (= rov_bridge.waterlinked).
PARSERS = {
    'nmea.parse_psimssb': nmea.parse_psimssb,
    'nmea.parse_hdt': nmea.parse_hdt,
    'nmea.parse_hdg': nmea.parse_hdg,
    'nmea.parse_dpt': nmea.parse_dpt,
    'nmea.parse_xdr': nmea.parse_xdr,
    'nmea.xdr_pressure_pa': nmea.xdr_pressure_pa,
    'nmea.parse_mtw': nmea.parse_mtw,
    'wl.parse_json': waterlinked.parse_json,  # alias: wl = waterlinked
    'wl.parse_serial': waterlinked.parse_serial,  # alias: wl = waterlinked
    'imc.decode_set_thruster_actuation': imc.decode_set_thruster_actuation,
    'imc.decode_stream': imc.decode_stream,
    'bar30.compensate': bar30.compensate,
    'bar30.crc4': bar30.crc4,
    'pwm.to_pwm_us': pwm.to_pwm_us,
    'pwm.from_pwm_us': pwm.from_pwm_us,
}
CLASSES = (
    'valid',
    'derived',
    'source-error',
    'no-checksum',
    'no-data',
    'unsupported',
    'legacy',
    'wrong-sensor',
)
#: the measurement a no-data sample leaves blank: None there is the only acceptable decode
BLANK_FIELD = {
    'nmea.parse_hdt': 'heading_deg',
    'nmea.parse_hdg': 'magnetic_deg',
    'nmea.parse_dpt': 'depth_m',
    'nmea.parse_mtw': 'celsius',
    'nmea.xdr_pressure_pa': None,
}


def _kv(text):
    return dict(w.split('=', 1) for w in text.split())


def _bar30_args(text):
    kv = _kv(text)
    prom = [int(w) for w in kv['prom'].split(',')]
    if 'd1' not in kv:  # bar30.crc4: prom=C0..C6
        return (prom,), {}
    return (int(kv['d1']), int(kv['d2']), prom), {'second_order': kv.get('order', '2') == '2'}


def _nmea_args(text, hdr):
    kw = {'require_checksum': hdr.get('require_checksum', '1') != '0'}
    if 'name' in hdr:
        kw['name'] = hdr['name']
    return (text,), kw


ARGUMENTS = {
    'nmea': _nmea_args,
    'wl': lambda text, hdr: ((text,), {}),
    'imc': lambda text, hdr: ((bytes.fromhex(text),), {}),
    'bar30': lambda text, hdr: _bar30_args(text),
    'pwm': lambda text, hdr: ((float(text.split('=', 1)[1]),), {}),
}


def load_samples():
    out = []
    for fn in sorted(os.listdir(SAMPLES)):
        if not fn.endswith('.txt'):
            continue
        cur = None
        with open(os.path.join(SAMPLES, fn), encoding='utf-8') as f:
            for line in f.read().splitlines():
                if line.startswith('## sample '):
                    parts = [p.strip() for p in line[len('## sample ') :].split('|')]
                    hdr = dict(p.split('=', 1) for p in parts[1:])
                    cur = {'file': fn, 'id': parts[0], 'hdr': hdr, 'expect': None, 'lines': []}
                    out.append(cur)
                elif cur is not None and line.startswith('## expect:') and not cur['lines']:
                    cur['expect'] = line[len('## expect:') :].strip()
                elif cur is not None and not (line.startswith('#') and not cur['lines']):
                    cur['lines'].append(line)
    for s in out:
        while s['lines'] and not s['lines'][-1].strip():
            s['lines'].pop()
        s['text'] = '\n'.join(s['lines'])
    return out


def parse_expect(text):
    """``key=<python literal>; key=...`` -> {key: value}."""
    if not text:
        return {}
    out = {}
    for item in re.split(r';\s*', text.strip()):
        if not item:
            continue
        k, v = item.split('=', 1)
        out[k.strip()] = ast.literal_eval(v.strip()) if v.strip() else None
    return out


ALL = load_samples() if os.path.isdir(SAMPLES) else []
SKIP = pytest.mark.skipif(
    not os.path.isdir(SAMPLES),
    reason='no protocol samples at %s (the shared/ folder beside the repository)' % SAMPLES,
)


def call(sample):
    hdr = sample['hdr']
    name = hdr['parser']
    text = sample['text']
    if hdr.get('strip_prefix') == '1':  # "<logger timestamp> <sentence>"
        text = text.split(' ', 1)[1]
    args, kw = ARGUMENTS[name.split('.', 1)[0]](text, hdr)
    return PARSERS[name](*args, **kw)


def view(name, result):
    """The result as the expect keys address it."""
    if name == 'imc.decode_set_thruster_actuation':
        tid, value, msg = result
        return {'tid': tid, 'value': value, 'msg': msg}
    if name == 'imc.decode_stream':
        msgs, tail = result
        return dict({'n': len(msgs), 'tail': tail}, **{'m%d' % i: m for i, m in enumerate(msgs)})
    if name == 'nmea.parse_xdr':
        return dict({'n': len(result)}, **{'m%d' % i: m for i, m in enumerate(result)})
    if not hasattr(result, '__dataclass_fields__'):
        return {'value': result}
    return result


def lookup(obj, key):
    """'m0.value', 'msg.src', 'cov[2][2]', 'n_transducers' in a decoded result."""
    head, *rest = key.split('.')
    m = re.fullmatch(r'(\w+)((?:\[\d+\])*)', head)
    name, idx = m.group(1), [int(i) for i in re.findall(r'\[(\d+)\]', m.group(2))]
    if isinstance(obj, dict):
        val = obj[name]
    elif name == 'cov':
        val = obj.covariance
    elif name == 'n_transducers':
        val = len(obj.transducers)
    else:
        val = getattr(obj, name)
    for i in idx:
        val = val[i]
    return lookup(val, '.'.join(rest)) if rest else val


def same(got, want):
    if isinstance(got, np.generic):
        got = got.item()
    if want is None or isinstance(want, bool) or isinstance(got, bool):
        return type(got) is type(want) and got == want
    if isinstance(want, (int, float)) and isinstance(got, (int, float)):
        return math.isfinite(got) and math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-12)
    return got == want


def mismatches(sample, result):
    v = view(sample['hdr']['parser'], result)
    bad = []
    for k, want in parse_expect(sample['expect']).items():
        try:
            got = lookup(v, k)
        except (AttributeError, KeyError, IndexError, TypeError) as e:
            bad.append('%s: not in the result (%s)' % (k, e))
            continue
        if not same(got, want):
            bad.append('%s = %r, expected %r' % (k, got, want))
    return bad


def judge(sample):
    """(ok, why) for one sample per its class."""
    cls = sample['hdr']['class']
    name = sample['hdr']['parser']
    try:
        result = call(sample)
    except ParseError as e:
        if cls in ('valid', 'derived'):
            return False, 'rejected: %s' % e
        return True, 'rejected: %s' % e
    except Exception as e:  # noqa: BLE001 - anything else is a failure of the parser
        return False, 'raised %s (not ParseError): %s' % (type(e).__name__, e)
    if cls in ('source-error', 'no-checksum'):
        return False, 'accepted: %r' % (result,)
    if cls == 'no-data':
        field = BLANK_FIELD.get(name, 'value')
        blank = result if field is None else getattr(result, field, 'missing')
        return (blank is None), 'decoded the blank measurement as %r' % (blank,)
    bad = mismatches(sample, result)
    if bad:
        return False, '; '.join(bad)
    if cls not in ('valid', 'derived') and not parse_expect(sample['expect']):
        return False, 'decoded without expect keys (cannot be shown correct): %r' % (result,)
    return True, 'decoded'


@SKIP
def test_every_sample_is_recognised():
    assert ALL, 'no samples in %s' % SAMPLES
    assert len({(s['file'], s['id']) for s in ALL}) == len(ALL)
    for s in ALL:
        assert s['hdr']['parser'] in PARSERS, (s['id'], s['hdr']['parser'])
        assert s['hdr']['class'] in CLASSES, (s['id'], s['hdr']['class'])
        assert s['text'], s['id']
        parse_expect(s['expect'])
        if s['hdr']['class'] in ('valid', 'derived'):
            assert s['expect'], s['id']


def _params():
    if not ALL:
        return [pytest.param(None, marks=SKIP, id='no-samples')]
    return [
        pytest.param(s, id='%s:%s:%s' % (s['hdr']['class'], s['file'][:-4], s['id'])) for s in ALL
    ]


@pytest.mark.parametrize('sample', _params())
def test_sample(sample):
    ok, why = judge(sample)
    assert ok, '%s (%s, class %s): %s' % (sample['id'], sample['file'], sample['hdr']['class'], why)


@SKIP
def test_pass_count_per_class(capsys):
    """Counts per class (printed with -s); every sample passes."""
    total, passed = Counter(), Counter()
    for s in ALL:
        total[s['hdr']['class']] += 1
        passed[s['hdr']['class']] += judge(s)[0]
    with capsys.disabled():
        print(
            '\nprotocol samples passing per class: '
            + ', '.join('%s %d/%d' % (c, passed[c], total[c]) for c in CLASSES if total[c])
        )
    assert passed == total


@SKIP
def test_water_tracking_sample_decodes_but_is_no_ground_velocity():
    """The derived json_v3.3 ``velocity_water`` report decodes (class derived), and the DVL input
    rejects it: a velocity relative to the water is no bottom-track velocity for the EKF."""
    from rov_bridge.inputs import DvlDecoder, Rejected

    water = [s for s in ALL if s['hdr']['class'] == 'derived' and '"velocity_water"' in s['text']]
    assert water
    for s in water:
        assert isinstance(call(s), waterlinked.WaterVelocityReport)
        with pytest.raises(Rejected, match='water'):
            DvlDecoder('json').decode(s['text'])
