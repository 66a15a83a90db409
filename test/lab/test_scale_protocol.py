"""Scale lines: the presets, units, flags, garbage, and lines cut anywhere in the stream."""
import pytest

from tams_pour.lab.scale_protocol import (
    PRESETS,
    BadLine,
    LineSplitter,
    format_line,
    protocol_from_options,
)


@pytest.mark.parametrize('preset', sorted(PRESETS))
@pytest.mark.parametrize('kg, stable', [(0.6523, True), (0.0, False), (-0.0121, True)])
def test_every_preset_reads_what_its_scale_sends(preset, kg, stable):
    protocol = PRESETS[preset]
    lines = list(LineSplitter().feed(format_line(preset, kg, stable)))
    assert len(lines) == 1
    reading = protocol.parse(lines[0])
    assert reading.kg == pytest.approx(round(kg * 1000, 1) / 1000, abs=1e-9)
    assert reading.stable == (stable if protocol.has_flag else None)


def test_units_are_converted_to_kilograms():
    p = PRESETS['plain']
    assert p.parse('1.5 kg').kg == 1.5
    assert p.parse('12 oz').kg == pytest.approx(0.340194, abs=1e-6)
    assert p.parse('2.2046 lb').kg == pytest.approx(1.0, abs=1e-4)
    assert p.parse(' 123.4').kg == pytest.approx(0.1234)       # no unit: the protocol's (g)
    with pytest.raises(BadLine, match="unknown unit 'dwt'"):
        p.parse('5 dwt')


def test_garbage_and_overloads_are_refused_with_the_reason():
    p = PRESETS['and']
    with pytest.raises(BadLine, match='not a reading'):
        p.parse('\ufffd\ufffdST,+0')
    with pytest.raises(BadLine, match="flag 'OL'"):
        p.parse('OL,+9999.9  g')
    with pytest.raises(BadLine, match='not a reading'):
        PRESETS['sics'].parse('ES')                              # MT-SICS: syntax error


def test_a_protocol_of_ones_own_needs_a_value_group():
    with pytest.raises(ValueError, match='named group'):
        protocol_from_options('plain', pattern=r'\d+ g')
    own = protocol_from_options('plain', pattern=r'W:(?P<value>\d+\.\d+)(?P<flag>[*]?)',
                                stable_flags=['*'], unstable_flags=[''])
    assert own.parse('W:12.50*').stable is True
    assert own.parse('W:12.50').stable is False
    with pytest.raises(ValueError, match="preset 'acme'"):
        protocol_from_options('acme')


def test_lines_cut_anywhere_come_out_whole():
    stream = b'ST,+00652.3  g\r\nUS,+00650.1  g\r\nST,+00649.9  g\n'
    for cut in range(1, len(stream)):
        splitter = LineSplitter()
        lines = list(splitter.feed(stream[:cut])) + list(splitter.feed(stream[cut:]))
        assert lines == ['ST,+00652.3  g', 'US,+00650.1  g', 'ST,+00649.9  g']


def test_a_reopened_port_skips_the_cut_line_and_garbage_cannot_grow_the_buffer():
    splitter = LineSplitter(max_length=64)
    splitter.reset()                                    # opened in the middle of a line
    assert list(splitter.feed(b'52.3 g\r\n650.1 g\r\n')) == ['650.1 g']
    assert list(splitter.feed(b'\x00' * 1000)) == []
    assert splitter.overflows == 1
    assert list(splitter.feed(b'1.0 g\n')) == ['1.0 g']
