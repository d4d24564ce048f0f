from setuptools import find_packages, setup

package_name = 'ubhand_control'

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
    description='Controllers, filters, kinematics handlers and identification (pure cores), and their nodes: kinematics task, joint control task, trajectory and glove sources.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'kinematics = ubhand_control.nodes.kinematics_node:main',
            'joint_control = ubhand_control.nodes.joint_control_node:main',
            'trajectory = ubhand_control.nodes.trajectory_node:main',
            'glove = ubhand_control.nodes.glove_node:main',
            'dlr_identify = ubhand_control.identify:main',
            'robot_state = ubhand_control.nodes.robot_state_node:main',
            'element_identification = ubhand_control.nodes.element_identification_node:main',
            'glove_emulator = ubhand_control.glove_emulator:main',
        ],
    },
)
