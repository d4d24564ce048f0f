from setuptools import find_packages, setup

package_name = 'daq_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'daq_bridge': ['stub/*.c']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='tendon-robots maintainers',
    maintainer_email='maintainers@tendon-robots.invalid',
    description='DAQ bridge: Sensoray 626 board description, channel maps, backends and the bridge node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'daq_bridge = daq_bridge.nodes.bridge_node:main',
        ],
    },
)
