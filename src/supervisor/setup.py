from setuptools import find_packages, setup

package_name = 'supervisor'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='tendon-robots maintainers',
    maintainer_email='maintainers@tendon-robots.invalid',
    description='Supervisor watchdog and MCAP recorder.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'supervisor = supervisor.nodes.supervisor_node:main',
            'recorder = supervisor.nodes.recorder_node:main',
        ],
    },
)
