"""Board quantization and the channel map behave like the Sensoray 626 and its wiring."""
import math
from pathlib import Path

import numpy as np
import pytest

from daq_bridge.core.backends import SimBackend, Status
from daq_bridge.core.board import SENSORAY_626
from daq_bridge.core.channels import InputDecoder, load_channel_map
from ubhand_description.core.validation import ConfigError

MAP_FILE = Path(__file__).resolve().parents[3] / "config" / "dlr_joint_channels.yaml"
RIG_MAP = Path(__file__).resolve().parents[3] / "config" / "tendon_rig_channels.yaml"
PENDULUM_MAP = Path(__file__).resolve().parents[3] / "config" / "pendulum_channels.yaml"


def test_s626_resolution_is_14_bit_out_16_bit_in_over_20_volts():
    assert math.isclose(SENSORAY_626.dac.lsb, 20.0 / 16383)
    assert math.isclose(SENSORAY_626.adc.lsb, 20.0 / 65535)
    volts = np.linspace(-10, 10, 1001)
    back = SENSORAY_626.dac.to_phys(SENSORAY_626.dac.from_phys(volts))
    assert np.max(np.abs(back - volts)) <= SENSORAY_626.dac.lsb / 2 + 1e-12
    assert SENSORAY_626.dac.from_phys(25.0) == 16383 and SENSORAY_626.dac.from_phys(-25.0) == 0


def test_torques_are_quantized_by_one_dac_code_and_clipped_at_the_limit():
    cmap = load_channel_map(MAP_FILE)
    torques = np.array([0.123456, -0.5])
    applied = cmap.decode_outputs(cmap.encode_outputs(torques))
    step = 0.106 * SENSORAY_626.dac.lsb
    assert np.all(np.abs(applied - torques) <= step / 2 + 1e-12)
    assert np.allclose(cmap.decode_outputs(cmap.encode_outputs(np.array([5.0, -5.0]))),
                       [1.0, -1.0], atol=step)
    assert np.all(np.abs(cmap.decode_outputs(cmap.zero_output_codes())) < step)


def test_encoders_quantize_to_one_count_and_unwrap_across_the_24_bit_limit():
    cmap = load_channel_map(MAP_FILE)
    decoder = InputDecoder(cmap)
    q = 2 * math.pi / 16384
    wrap_angle = (1 << 23) * q                  # where a 24-bit counter wraps to negative
    path = np.array([0.0, 0.1234, wrap_angle - 0.01, wrap_angle + 0.01, -0.3])
    for tick, theta in enumerate(path):
        _, counters = cmap.encode_inputs({"theta": theta, "alpha": 0.0, "beta": 0.0}, tick)
        time, positions = decoder.decode(counters)
        if tick < 4:                            # steps smaller than half the counter span
            assert abs(positions[0] - theta) <= q / 2 + 1e-9
        assert math.isclose(time, tick * 1e-3)


def test_an_encoder_offset_is_the_angle_at_zero_counts():
    """The pendulum's encoder counts from hanging (theta = pi from upright): the virtual
    board gives 0 counts there, as a real one powered there does, and the bridge reads pi."""
    cmap = load_channel_map(PENDULUM_MAP)
    decoder = InputDecoder(cmap)
    _, counters = cmap.encode_inputs({"theta": math.pi, "alpha": 0.0}, 0)
    assert counters[cmap.encoders[0].counter] == 0
    assert decoder.decode(counters)[1][0] == pytest.approx(math.pi, abs=1e-12)
    _, counters = cmap.encode_inputs({"theta": 0.1, "alpha": 0.0}, 1)
    assert decoder.decode(counters)[1][0] == pytest.approx(0.1, abs=math.pi / 4096)


@pytest.mark.parametrize("source, edit, message", [
    (MAP_FILE, lambda t: t.replace("dac: 1", "dac: 4"), "dac 4 does not exist on s626"),
    (MAP_FILE, lambda t: t.replace("counter: 2", "counter: 0"), "counter channel is used twice"),
    (MAP_FILE, lambda t: t.replace("board: s626", "board: pci6221"), "board: 'pci6221' is not allowed|unknown"),
    (MAP_FILE, lambda t: t.replace("sign: 1}\n  alpha", "sign: 0}\n  alpha"), "'sign' must be"),
    (MAP_FILE, lambda t: t + "extra: 1\n", "unknown key"),
    (MAP_FILE, lambda t: t.replace("scale: 0.106, limit: 1.0}\n  beta", "scale: 0.0, limit: 1.0}\n  beta"),
     "'scale' is 0"),
    (RIG_MAP, lambda t: t.replace("adc: 3", "adc: 2"), "adc channel is used twice"),
    (RIG_MAP, lambda t: t.replace("adc: 3", "adc: 16"), "adc 16 does not exist"),
    (RIG_MAP, lambda t: t.replace("t_out: {adc: 3, scale: 10.0, joint: x_load, field: effort}\n", ""),
     r"joints \['x_load'\] have no effort"),
    (RIG_MAP, lambda t: t.replace("joint: x_load, field: effort", "joint: x_act, field: effort"),
     "x_act.effort is already measured"),
])
def test_a_bad_channel_map_is_refused_with_the_reason(tmp_path, source, edit, message):
    path = tmp_path / "map.yaml"
    path.write_text(edit(source.read_text()))
    with pytest.raises(ConfigError, match=message):
        load_channel_map(path)


def test_sim_backend_reports_errors_as_results():
    sent = []
    backend = SimBackend(load_channel_map(MAP_FILE), sent.append)
    assert backend.write(np.zeros(2)).status is Status.ERROR          # not active yet
    assert backend.configure().ok and backend.activate().ok
    assert backend.read()[0].status is Status.NO_DATA
    assert backend.receive(np.zeros(5)).status is Status.ERROR       # wrong length
    assert backend.write(np.zeros(3)).status is Status.ERROR
    assert backend.write(np.array([0.1, 0.2])).ok and len(sent[-1]) == 4
    assert backend.deactivate().ok
    assert np.all(np.abs(backend.channel_map.decode_outputs(sent[-1])) < 1e-3)  # zeroed



def test_analog_inputs_quantize_to_one_adc_code_and_fill_joint_fields():
    cmap = load_channel_map(RIG_MAP)
    signals = {"x_act": 0.0123, "x_load": -0.004, "t_in": 7.5, "t_out": 6.25}
    adc, counters = cmap.encode_inputs(signals, tick=3)
    values = cmap.decode_analog(adc)
    for channel, value in zip(cmap.analog, values):
        assert abs(value - signals[channel.name]) <= channel.scale * SENSORAY_626.adc.lsb / 2 + 1e-12
    names, fields = cmap.joint_fields(np.zeros(0), values)
    assert names == cmap.joints == ["x_act", "x_load"]
    assert np.allclose(fields["position"], [0.0123, -0.004], atol=1e-6)
    assert np.allclose(fields["effort"], [7.5, 6.25], atol=2e-3)
